"""Table states and table events as our game's ``GameState`` and ``GameEvent``.

``GameState`` (one per row of ``table/states.csv``: the dataset writes the world state at each
table event, so the state is piecewise constant between them):

- ``block/<n>`` for every block, kind ``stock``, ``present`` while it can be picked: on the table,
  not held and not resting on a destination (a placed block is shown by its destination instead);
- ``cell/<step>`` for every step's destination, kind ``cell``, ``block_type`` of the step's block,
  ``complete`` while some block rests on it;
- ``held``: the block in the hand (of two held at once, the later grasped), ``gripper`` ``closed``
  while a block is held, ``open`` otherwise; no tip (the hand is not tracked);
- ``placed`` = complete destinations, ``to_place`` = all destinations (step 0 included).

``GameEvent``: ``start`` → ``trial_start``; ``grasp`` → ``pick`` of ``block/<n>``; ``release`` →
``place`` on the destination the block now rests on, or ``mismatch`` (``object_id`` ``None``) when it
rests on none (put back, set aside); ``end`` → ``trial_complete``. A grasp of a block already held,
a release of a block not held, and a release without a state row at its time are faults.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable
from dataclasses import dataclass, field

from devices.gaipat.records import TableEvent, TableState
from devices.gaipat.tables import Fault
from devices.gaipat.world import Figure, Footprint, block_id
from runtime.messages import GameEvent, GameEventKind, GameObject, GameState, HeldPiece

Clock = Callable[[int], int]
"""Dataset milliseconds to session nanoseconds."""


def _objects(state: TableState, figure: Figure) -> tuple[list[GameObject], int]:
    resting = figure.resting(state.blocks)
    objects = []
    for b, pose in sorted(state.blocks.items()):
        fp = Footprint.of(pose.corners, figure.frame)
        objects.append(
            GameObject(
                id=block_id(b),
                kind="stock",
                block_type=figure.types[b],
                orientation=fp.orientation,
                x_mm=fp.x_mm,
                y_mm=fp.y_mm,
                size_mm=fp.size_mm,
                present=not pose.held and b not in resting,
            )
        )
    complete = {cell.step for cell in resting.values()}
    for cell in figure.cells:
        fp = cell.footprint
        objects.append(
            GameObject(
                id=cell.id,
                kind="cell",
                block_type=cell.block_type,
                orientation=fp.orientation,
                x_mm=fp.x_mm,
                y_mm=fp.y_mm,
                size_mm=fp.size_mm,
                complete=cell.step in complete,
            )
        )
    return objects, len(complete)


@dataclass
class StateConverter:
    """Turns each table state into a ``GameState``; remembers the order blocks were taken in."""

    figure: Figure
    clock: Clock
    seq: int = 0
    _held_order: list[int] = field(default_factory=list)

    def convert(self, state: TableState) -> GameState:
        held_now = {b for b, pose in state.blocks.items() if pose.held}
        self._held_order = [b for b in self._held_order if b in held_now]
        self._held_order += sorted(held_now - set(self._held_order))
        held = None
        if self._held_order:
            b = self._held_order[-1]
            fp = Footprint.of(state.blocks[b].corners, self.figure.frame)
            held = HeldPiece(block_type=self.figure.types[b], orientation=fp.orientation, from_id=block_id(b))
        objects, complete = _objects(state, self.figure)
        msg = GameState(
            t_ns=self.clock(state.t_ms),
            seq=self.seq,
            trial=self.figure.index,
            running=True,
            objects=objects,
            held=held,
            gripper="closed" if held else "open",
            gripper_progress=1.0 if held else 0.0,
            tip_x_mm=None,
            tip_y_mm=None,
            placed=complete,
            to_place=len(self.figure.cells),
        )
        self.seq += 1
        return msg


class StateLookup:
    """Table states by time."""

    def __init__(self, states: list[TableState]) -> None:
        self._states = states
        self._t = [s.t_ms for s in states]

    def at(self, t_ms: int) -> TableState | None:
        """The state written at exactly ``t_ms`` (the dataset writes one per event)."""
        i = bisect.bisect_right(self._t, t_ms) - 1
        return self._states[i] if i >= 0 and self._t[i] == t_ms else None

    def at_or_before(self, t_ms: int) -> TableState | None:
        i = bisect.bisect_right(self._t, t_ms) - 1
        return self._states[i] if i >= 0 else None


_KINDS: dict[str, GameEventKind] = {"start": "trial_start", "end": "trial_complete"}


@dataclass
class EventConverter:
    """Turns table events into ``GameEvent``s, checking grasps and releases against what is held."""

    figure: Figure
    clock: Clock
    states: StateLookup
    seq: int = 0
    placed: int = 0
    held: set[int] = field(default_factory=set)

    def _event(self, ev: TableEvent, kind: GameEventKind, object_id: str | None, b: int | None) -> GameEvent:
        state = self.states.at_or_before(ev.t_ms)
        complete = len({c.step for c in self.figure.resting(state.blocks).values()}) if state else 0
        orientation = None
        if b is not None and state is not None and b in state.blocks:
            orientation = Footprint.of(state.blocks[b].corners, self.figure.frame).orientation
        msg = GameEvent(
            t_ns=self.clock(ev.t_ms),
            seq=self.seq,
            trial=self.figure.index,
            kind=kind,
            object_id=object_id,
            block_type=None if b is None else self.figure.types[b],
            orientation=orientation,
            placed=self.placed,
            complete_cells=complete,
        )
        self.seq += 1
        return msg

    def convert(self, ev: TableEvent) -> GameEvent | str:
        """The event, or why it was skipped."""
        if ev.kind in _KINDS:
            return self._event(ev, _KINDS[ev.kind], None, None)
        b = ev.block
        if b is None or b not in self.figure.types:
            return f"{ev.kind} of block {b}, which is not in setup/blocks.csv"
        if ev.kind == "grasp":
            if b in self.held:
                return f"grasp of block {b}, which is already held"
            self.held.add(b)
            return self._event(ev, "pick", block_id(b), b)
        if b not in self.held:
            return f"release of block {b}, which is not held (no grasp of it before)"
        self.held.discard(b)
        state = self.states.at(ev.t_ms)
        if state is None or b not in state.blocks:
            return f"release of block {b}: no table state at {ev.t_ms} ms, so where it went is unknown"
        cell = self.figure.nearest_cell(state.blocks[b])
        if cell is None:
            return self._event(ev, "mismatch", None, b)
        self.placed += 1
        return self._event(ev, "place", cell.id, b)


def convert_events(
    events: list[tuple[int, TableEvent]], converter: EventConverter, path_fault: Callable[[int, str], Fault]
) -> tuple[list[GameEvent], list[Fault]]:
    """Every event that converts, and a fault (file, line) for each that does not."""
    out: list[GameEvent] = []
    faults: list[Fault] = []
    for line, ev in events:
        result = converter.convert(ev)
        if isinstance(result, str):
            faults.append(path_fault(line, result))
        else:
            out.append(result)
    return out, faults
