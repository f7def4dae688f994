"""The block-copy game's rules, free of any drawing or I/O, deterministic from the trial's seed.

Time is injected: every call carries the session time ``t_ns``, and the gripper's animations finish
at exactly ``start + gripper_ns``, whenever the next call arrives. Each call first finishes every
animation due by its time and returns the events that produced, followed by its own.

Rules (the paper's, with the readings its text leaves open):

- Pick: ``trigger_down`` with the gripper open and empty, the tip known, at most
  ``max_tip_distance_mm`` in front of the screen and within ``pick_radius_mm`` of a present stock
  piece (the nearest wins) emits ``pick`` and starts closing. Any other ``trigger_down`` does nothing.
  The piece stays in its slot while the gripper closes and is held once it has closed; the slot is
  then refilled with a new piece of that type in a random orientation while the type has more open
  cells than the one now held, and is left empty otherwise.
- Rotate: the rotate button turns the held piece a quarter turn clockwise, only while ``closed``.
- Release: ``trigger_up`` while ``closed`` starts opening and emits ``place`` if the nearest cell
  within ``place_radius_mm`` (with the tip near enough to the screen) is open and has the held
  piece's type and orientation, ``mismatch`` otherwise. A placed cell becomes complete, and a
  mismatched piece returns to its type's slot (or is discarded if the slot is occupied), once the
  gripper has opened. A ``trigger_up`` while the gripper is still closing takes effect the moment it
  has closed; the resulting event carries that moment as ``t_ns`` and the release's ``handle_seq``.
- The trial is complete when every cell is: ``trial_complete`` is emitted and input is ignored.

Times that go backwards are treated as the latest time seen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from game.blocks import N_BLOCK_TYPES, N_ORIENTATIONS, rotate_cw
from game.layout import Layout
from game.params import GameParams
from game.trial import TrialSetup
from runtime.messages import (
    GameEvent,
    GameEventKind,
    GameObject,
    GameState,
    GripperState,
    HandleKind,
    HeldPiece,
)


@dataclass(frozen=True)
class _Tip:
    x_mm: float
    y_mm: float
    z_mm: float


@dataclass(frozen=True)
class _Release:
    t_ns: int
    handle_seq: int | None


def stock_id(block_type: int) -> str:
    """The object id of the stock slot of ``block_type``."""
    return f"stock/{block_type}"


def cell_id(index: int) -> str:
    """The object id of pattern cell ``index`` (row-major)."""
    return f"cell/{index}"


class BlockCopyGame:
    """One trial of the block-copy task: feed it tip positions and handle events, read its state."""

    def __init__(self, params: GameParams, seed: int, trial: int = 0) -> None:
        self.params = params
        self.trial = trial
        self.layout = Layout.from_params(params)
        self._rng = np.random.default_rng(seed)
        self.setup = TrialSetup.generate(params, self._rng)
        self._complete = [i in self.setup.pre_completed for i in range(params.n_cells)]
        self._stock: list[int | None] = [
            int(self._rng.integers(N_ORIENTATIONS)) if self._open_count(t) else None
            for t in range(N_BLOCK_TYPES)
        ]
        self._started = False
        self._finished = False
        self._now_ns = 0
        self._tip: _Tip | None = None
        self._gripper: GripperState = "open"
        self._anim_start_ns = 0
        self._picking: int | None = None  # block type being picked while closing
        self._held: HeldPiece | None = None
        self._tip_t_ns: int | None = None
        self._pending_release: _Release | None = None
        self._drop_cell: int | None = None  # where the piece goes when opening ends; None: mismatch
        self._events: list[GameEvent] = []
        self._paused_ns: int | None = None  # the experimenter's pause began (session ns)

    # --- queries ------------------------------------------------------------------------------

    @property
    def running(self) -> bool:
        """Started, not yet complete, and not paused."""
        return self._started and not self._finished and self._paused_ns is None

    @property
    def paused(self) -> bool:
        return self._paused_ns is not None

    @property
    def finished(self) -> bool:
        return self._finished

    @property
    def complete_cells(self) -> int:
        return sum(self._complete)

    @property
    def placed(self) -> int:
        """Cells completed by the participant (pre-completed ones not counted)."""
        return self.complete_cells - self.params.pre_completed

    @property
    def gripper(self) -> GripperState:
        return self._gripper

    @property
    def held(self) -> HeldPiece | None:
        """The piece in the gripper: set once closed, until it has opened again."""
        return self._held

    def is_complete(self, index: int) -> bool:
        return self._complete[index]

    def stock_orientation(self, block_type: int) -> int | None:
        """The orientation of the piece in the slot of ``block_type``; ``None`` if the slot is empty."""
        return self._stock[block_type]

    def gripper_progress(self, t_ns: int) -> float:
        """Fraction of the running animation done at ``t_ns``; 1.0 when closed, 0.0 when open.
        While paused, the fraction done when the pause began (the animation waits)."""
        if self._gripper in ("closing", "opening"):
            at_ns = max(t_ns, self._now_ns)
            if self._paused_ns is not None:
                at_ns = min(at_ns, self._paused_ns)
            elapsed_ns = at_ns - self._anim_start_ns
            return min(1.0, max(0.0, elapsed_ns / self.params.gripper_ns))
        return 1.0 if self._gripper == "closed" else 0.0

    # --- inputs -------------------------------------------------------------------------------

    def start(self, t_ns: int) -> list[GameEvent]:
        """Start the trial: emits ``trial_start``; input before this is ignored."""
        if not self._started:
            self._started = True
            self._now_ns = max(self._now_ns, t_ns)
            self._emit("trial_start", t_ns)
        return self._drain()

    def pause(self, t_ns: int) -> list[GameEvent]:
        """Hold the trial at ``t_ns`` (the experimenter's pause; emits ``paused``): what was due
        by then finishes, then nothing moves and input is ignored until :meth:`resume`."""
        if self.running:
            self._advance(t_ns)
            self._paused_ns = max(t_ns, self._now_ns)
            self._emit("paused", self._paused_ns)
        return self._drain()

    def resume(self, t_ns: int) -> list[GameEvent]:
        """Go on from a pause (emits ``resumed``): a gripper animation that the pause cut into
        takes the rest of its time from here."""
        paused_ns = self._paused_ns
        if paused_ns is not None:
            t_ns = max(t_ns, paused_ns)
            if self._gripper in ("closing", "opening"):
                self._anim_start_ns += t_ns - paused_ns
            self._paused_ns = None
            self._now_ns = max(self._now_ns, t_ns)
            self._emit("resumed", t_ns)
        return self._drain()

    def step(self, t_ns: int) -> list[GameEvent]:
        """Advance the gripper animations to ``t_ns``; returns the events that caused."""
        self._advance(t_ns)
        return self._drain()

    def set_tip(
        self, x_mm: float, y_mm: float, z_mm: float, t_ns: int, valid: bool = True
    ) -> list[GameEvent]:
        """The tip's position in screen mm (``z_mm``: distance in front of the screen); ``valid``
        false means the tip is not tracked."""
        self._advance(t_ns)
        self._tip = _Tip(x_mm, y_mm, z_mm) if valid else None
        self._tip_t_ns = max(self._tip_t_ns or 0, t_ns)
        return self._drain()

    def handle(self, kind: HandleKind, t_ns: int, handle_seq: int | None = None) -> list[GameEvent]:
        """A handle event (``trigger_down``, ``trigger_up`` or ``rotate``) at ``t_ns``."""
        self._advance(t_ns)
        if self.running:
            if kind == "trigger_down":
                self._on_trigger_down(t_ns, handle_seq)
            elif kind == "trigger_up":
                self._on_trigger_up(t_ns, handle_seq)
            elif kind == "rotate":
                self._on_rotate(t_ns, handle_seq)
        return self._drain()

    def state_message(self, t_ns: int, highlight_id: str | None = None) -> GameState:
        """The whole visible game at ``t_ns`` (call :meth:`step` first to finish due animations)."""
        return GameState(
            t_ns=t_ns,
            trial=self.trial,
            running=self.running,
            objects=self._stock_objects() + self._cell_objects(),
            held=self._held,
            gripper=self._gripper,
            gripper_progress=self.gripper_progress(t_ns),
            tip_x_mm=None if self._tip is None else self._tip.x_mm,
            tip_y_mm=None if self._tip is None else self._tip.y_mm,
            placed=self.placed,
            to_place=self.params.to_place,
            highlight_id=highlight_id,
            tip_t_ns=self._tip_t_ns,
            paused=self.paused,
        )

    # --- handle events ------------------------------------------------------------------------

    def _on_trigger_down(self, t_ns: int, handle_seq: int | None) -> None:
        if self._gripper != "open":
            return
        block_type = self._nearest_stock()
        if block_type is None:
            return
        orientation = self._stock[block_type]
        self._picking = block_type
        self._start_animation("closing", t_ns)
        self._emit("pick", t_ns, stock_id(block_type), block_type, orientation, handle_seq)

    def _on_trigger_up(self, t_ns: int, handle_seq: int | None) -> None:
        if self._gripper == "closing":
            self._pending_release = _Release(t_ns, handle_seq)
        elif self._gripper == "closed":
            self._release(t_ns, handle_seq)

    def _on_rotate(self, t_ns: int, handle_seq: int | None) -> None:
        held = self._held
        if self._gripper != "closed" or held is None:
            return
        self._held = HeldPiece(
            block_type=held.block_type, orientation=rotate_cw(held.orientation), from_id=held.from_id
        )
        self._emit("rotate", t_ns, held.from_id, held.block_type, self._held.orientation, handle_seq)

    def _release(self, t_ns: int, handle_seq: int | None) -> None:
        held = self._held
        assert held is not None
        cell = self._nearest_cell()
        matches = (
            cell is not None
            and not self._complete[cell]
            and self.setup.cell_types[cell] == held.block_type
            and self.setup.cell_orientations[cell] == held.orientation
        )
        self._drop_cell = cell if matches else None
        self._start_animation("opening", t_ns)
        object_id = None if cell is None else cell_id(cell)
        added = 1 if matches else 0
        self._emit(
            "place" if matches else "mismatch",
            t_ns,
            object_id,
            held.block_type,
            held.orientation,
            handle_seq,
            added=added,
        )

    # --- animations ---------------------------------------------------------------------------

    def _advance(self, t_ns: int) -> None:
        """Finish, in time order, every animation due by ``t_ns`` (by the pause, while paused)."""
        if self._paused_ns is not None:
            t_ns = min(t_ns, self._paused_ns)
        while self._gripper in ("closing", "opening"):
            end_ns = self._anim_start_ns + self.params.gripper_ns
            if end_ns > t_ns:
                break
            self._now_ns = max(self._now_ns, end_ns)
            if self._gripper == "closing":
                self._finish_closing(end_ns)
            else:
                self._finish_opening(end_ns)
        self._now_ns = max(self._now_ns, t_ns)

    def _finish_closing(self, end_ns: int) -> None:
        block_type = self._picking
        orientation = self._stock[block_type] if block_type is not None else None
        assert block_type is not None and orientation is not None
        self._picking = None
        self._held = HeldPiece(block_type=block_type, orientation=orientation, from_id=stock_id(block_type))
        self._stock[block_type] = (
            int(self._rng.integers(N_ORIENTATIONS)) if self._open_count(block_type) > 1 else None
        )
        self._gripper = "closed"
        release = self._pending_release
        if release is not None:
            self._pending_release = None
            self._release(end_ns, release.handle_seq)

    def _finish_opening(self, end_ns: int) -> None:
        held = self._held
        assert held is not None
        self._held = None
        self._gripper = "open"
        if self._drop_cell is not None:
            self._complete[self._drop_cell] = True
            self._drop_cell = None
            if all(self._complete):
                self._finished = True
                self._emit("trial_complete", end_ns)
        elif self._stock[held.block_type] is None:
            self._stock[held.block_type] = held.orientation

    def _start_animation(self, state: GripperState, t_ns: int) -> None:
        """Start at the causing event's time, not at the newest time seen: the gripper's timing
        then does not depend on how late the event reached the game."""
        self._gripper = state
        self._anim_start_ns = t_ns

    # --- geometry -----------------------------------------------------------------------------

    def _tip_in_reach(self) -> _Tip | None:
        tip = self._tip
        if tip is None or tip.z_mm > self.params.max_tip_distance_mm:
            return None
        return tip

    def _nearest_stock(self) -> int | None:
        present = [t for t in range(N_BLOCK_TYPES) if self._stock[t] is not None]
        return self._nearest(self.layout.stock_centres_mm, present, self.params.pick_radius_mm)

    def _nearest_cell(self) -> int | None:
        every = list(range(self.params.n_cells))
        return self._nearest(self.layout.cell_centres_mm, every, self.params.place_radius_mm)

    def _nearest(
        self, centres: tuple[tuple[float, float], ...], indices: list[int], radius_mm: float
    ) -> int | None:
        tip = self._tip_in_reach()
        if tip is None:
            return None
        best: int | None = None
        best_mm = radius_mm
        for i in indices:
            distance_mm = math.dist((tip.x_mm, tip.y_mm), centres[i])
            if distance_mm <= best_mm:
                best, best_mm = i, distance_mm
        return best

    def _open_count(self, block_type: int) -> int:
        return sum(
            1 for i, t in enumerate(self.setup.cell_types) if t == block_type and not self._complete[i]
        )

    # --- messages -----------------------------------------------------------------------------

    def _stock_objects(self) -> list[GameObject]:
        size_mm = self.layout.piece_mm
        objects = []
        for t, (x_mm, y_mm) in enumerate(self.layout.stock_centres_mm):
            orientation = self._stock[t]
            objects.append(
                GameObject(
                    id=stock_id(t),
                    kind="stock",
                    block_type=t,
                    orientation=orientation or 0,
                    x_mm=x_mm,
                    y_mm=y_mm,
                    size_mm=size_mm,
                    present=orientation is not None,
                )
            )
        return objects

    def _cell_objects(self) -> list[GameObject]:
        size_mm = self.layout.piece_mm
        return [
            GameObject(
                id=cell_id(i),
                kind="cell",
                block_type=self.setup.cell_types[i],
                orientation=self.setup.cell_orientations[i],
                x_mm=x_mm,
                y_mm=y_mm,
                size_mm=size_mm,
                complete=self._complete[i],
            )
            for i, (x_mm, y_mm) in enumerate(self.layout.cell_centres_mm)
        ]

    def _emit(
        self,
        kind: GameEventKind,
        t_ns: int,
        object_id: str | None = None,
        block_type: int | None = None,
        orientation: int | None = None,
        handle_seq: int | None = None,
        added: int = 0,
    ) -> None:
        self._events.append(
            GameEvent(
                t_ns=t_ns,
                trial=self.trial,
                kind=kind,
                object_id=object_id,
                block_type=block_type,
                orientation=orientation,
                placed=self.placed + added,
                complete_cells=self.complete_cells + added,
                handle_seq=handle_seq,
            )
        )

    def _drain(self) -> list[GameEvent]:
        events, self._events = self._events, []
        return events
