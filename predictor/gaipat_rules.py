"""The candidate sets of the GAIPAT assembly task (imported by :mod:`devices.gaipat`).

GAIPAT's participants build a Duplo figure from on-screen instructions; each step names one block
(highlighted in its storage area) and its destination. From one :class:`~runtime.messages.GameState`
and the recording's metadata ``steps`` (``[{"step", "block", "cell", "level"}, ...]``):

- **pick** candidates = the blocks the figure still needs: the present block of every step whose
  destination is not complete. Participants grasp the named block in 98 % of grasps, so this set
  (median 5 blocks) describes the choice; the free blocks the figure never uses (half the table)
  are not candidates. A candidate's partners are its *matching destinations*: the buildable open
  destinations of its type (blocks of one type are interchangeable, and participants swap them).
- **place** candidates = the buildable open destinations: not complete and, for stacked figures,
  not above an open destination (the lowest open cell of each stack). Destinations of one stack
  share x and y, so a gaze-only model could not tell them apart, and only the lowest can be built
  on. ``matches`` = the held block's type; ``complete`` is then always false.
- **the order of steps**: the instructions show one step at a time, so each candidate also carries
  its rank among the open steps (:class:`~predictor.candidates.PickContext`): for a pick, how many
  open steps come before the first one naming the block, and before the first one needing its
  type; for a place, before the step whose destination it is, and before it among the open steps
  of the held block's type. The joint model and the ``next_step`` baseline read them.

``vap_sigma_mm`` and ``gap_fill`` are the feature parameters suited to this table (docs/gaipat.md):
σ about one block, and a gap read as no attention (68 % of the table's samples have no gaze,
mostly while the participant reads the screen).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass

from predictor.candidates import PickContext, PlaceContext
from predictor.errors import DatasetError
from runtime.messages import GameObject, GameState

#: A Duplo cube's side (2 × 2 studs of 15.8 mm); a brick is one cube by two.
CUBE_MM = 31.7
#: σ of the VAP on the GAIPAT table (chosen with participants held out, docs/gaipat.md).
GAIPAT_SIGMA_MM = 32.0
#: Footprints overlapping by less than this (mm, both axes) do not support each other.
OVERLAP_MARGIN_MM = 5.0


@dataclass(frozen=True)
class GaipatRules:
    """Figure-aware candidate sets for one GAIPAT recording (its figure's steps)."""

    #: (the step's block id, its destination id, the destination's level), in the instructions' order
    steps: tuple[tuple[str, str, int], ...]
    vap_sigma_mm: float = GAIPAT_SIGMA_MM
    #: A gap on the table's tracker is mostly gaze elsewhere (the instruction screen, which the
    #: table tracker does not see) or the eyes hidden by the arms: no attention.
    gap_fill: str = "zero"
    #: A pick is low-chance when at least this many candidates have a matching destination.
    low_chance_pick_valid: int = 4
    #: A place is low-chance when the held block's type matches at least this many buildable
    #: destinations (the type alone decides the others: 852 of 1203 places here).
    low_chance_place_open: int = 2

    @classmethod
    def from_metadata(cls, meta: Mapping[str, str]) -> GaipatRules:
        """The rules of a recording whose ``blockcopy.session`` metadata has ``steps``."""
        try:
            steps = sorted(json.loads(meta["steps"]), key=lambda s: int(s["step"]))
            return cls(tuple((f"block/{int(s['block'])}", str(s["cell"]), int(s["level"])) for s in steps))
        except (KeyError, TypeError, ValueError) as err:
            raise DatasetError(
                f"GAIPAT metadata 'steps' {meta.get('steps', '')[:80]!r}: expected a JSON list of "
                f'{{"step", "block", "cell", "level"}} ({err})'
            ) from err

    def buildable(self, state: GameState) -> list[GameObject]:
        """The open destinations that can be built on now (no open destination beneath)."""
        level = {cell: lvl for _, cell, lvl in self.steps}
        open_cells = [o for o in state.objects if o.kind == "cell" and not o.complete]
        return [
            c
            for c in open_cells
            if not any(level.get(o.id, 0) < level.get(c.id, 0) and _overlap(o, c) for o in open_cells)
        ]

    def open_steps(self, state: GameState) -> list[tuple[str, GameObject]]:
        """(block id, destination) of every step whose destination is not complete, in the
        instructions' order."""
        objects = {o.id: o for o in state.objects}
        return [(b, objects[c]) for b, c, _ in self.steps if c in objects and not objects[c].complete]

    def pick(self, state: GameState) -> PickContext:
        open_steps = self.open_steps(state)
        needed = {b for b, _ in open_steps}
        stock = [o for o in state.objects if o.kind == "stock" and o.present and o.id in needed]
        cells = self.buildable(state)
        partners = tuple(tuple(c.id for c in cells if c.block_type == s.block_type) for s in stock)
        blocks = [b for b, _ in open_steps]
        types = [cell.block_type for _, cell in open_steps]
        return PickContext(
            tuple(s.id for s in stock),
            partners,
            tuple(blocks.index(s.id) for s in stock),
            tuple(types.index(s.block_type) if s.block_type in types else len(types) for s in stock),
        )

    def place(self, state: GameState, held_type: int) -> PlaceContext:
        cells = self.buildable(state)
        destinations = [cell.id for _, cell in self.open_steps(state)]
        of_type = [cell.id for _, cell in self.open_steps(state) if cell.block_type == held_type]
        return PlaceContext(
            tuple(c.id for c in cells),
            tuple(c.block_type == held_type for c in cells),
            tuple(c.complete for c in cells),
            tuple(destinations.index(c.id) if c.id in destinations else len(destinations) for c in cells),
            tuple(of_type.index(c.id) if c.id in of_type else len(of_type) for c in cells),
        )

    def pick_is_low_chance(self, context: PickContext) -> bool:
        return sum(1 for p in context.partners if p) >= self.low_chance_pick_valid

    def place_is_low_chance(self, context: PlaceContext) -> bool:
        return sum(context.matches) >= self.low_chance_place_open


def _extent_mm(o: GameObject) -> tuple[float, float]:
    """(x, y) extent of a footprint: ``size_mm`` is the long side, ``orientation`` 1 runs it along x."""
    short = min(o.size_mm, CUBE_MM)
    return (o.size_mm, short) if o.orientation == 1 else (short, o.size_mm)


def _overlap(a: GameObject, b: GameObject) -> bool:
    (aw, ah), (bw, bh) = _extent_mm(a), _extent_mm(b)
    return (
        abs(a.x_mm - b.x_mm) < (aw + bw) / 2 - OVERLAP_MARGIN_MM
        and abs(a.y_mm - b.y_mm) < (ah + bh) / 2 - OVERLAP_MARGIN_MM
    )
