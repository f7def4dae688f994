"""Which objects compete for an action, and the task context each candidate carries.

This is the one place that knows the block-copy task's rules, so another dataset (GAIPAT: moving
Duplo blocks, other candidate sets) replaces :class:`BlockCopyRules` and nothing else. The rules
work on one :class:`~runtime.messages.GameState`: the state just before the action.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from runtime.messages import GameObject, GameState

#: A task step rank of a task without an order of steps (the block-copy game: any order).
NO_ORDER = -1


@dataclass(frozen=True)
class PickContext:
    """The candidates of a pick and, per candidate, the cells its piece could go to (open, same type).

    For a task with an order of steps (GAIPAT's instructions), per candidate: ``step_rank``, how many
    open steps come before the first open step that names it (0: the next step's block), and
    ``type_rank``, the same for the first open step that needs a block of its type (blocks of one
    type are interchangeable). Empty: the task has no order (:data:`NO_ORDER` in the rows)."""

    candidates: tuple[str, ...]
    partners: tuple[tuple[str, ...], ...]
    step_rank: tuple[int, ...] = ()
    type_rank: tuple[int, ...] = ()


@dataclass(frozen=True)
class PlaceContext:
    """The candidates of a place and, per candidate, whether it matches the held piece's type and
    whether it is already complete.

    For a task with an order of steps, per candidate: ``step_rank``, how many open steps come before
    the step whose destination it is, and ``type_rank``, the same counting only the open steps whose
    destination takes the held block's type (0: where the next step of that type goes). Empty: the
    task has no order."""

    candidates: tuple[str, ...]
    matches: tuple[bool, ...]
    complete: tuple[bool, ...]
    step_rank: tuple[int, ...] = ()
    type_rank: tuple[int, ...] = ()


class Rules(Protocol):
    """What the episodes need of a task's rules (:class:`BlockCopyRules`, ``GaipatRules``)."""

    @property
    def vap_sigma_mm(self) -> float:
        """The VAP σ suited to the task's object sizes, used when the user gives none."""
        ...

    @property
    def gap_fill(self) -> str:
        """How tracking gaps are read (:data:`predictor.series.GAP_FILLS`) when the user gives none."""
        ...

    def pick(self, state: GameState) -> PickContext: ...

    def place(self, state: GameState, held_type: int) -> PlaceContext: ...

    def pick_is_low_chance(self, context: PickContext) -> bool: ...

    def place_is_low_chance(self, context: PlaceContext) -> bool: ...


def is_open_match(cell: GameObject, block_type: int) -> bool:
    return cell.kind == "cell" and cell.block_type == block_type and not cell.complete


@dataclass(frozen=True)
class BlockCopyRules:
    """The paper's candidate sets: pick = the present stock pieces; place = every pattern cell."""

    #: The paper's σ (its pieces on the screen are about 60 mm across).
    vap_sigma_mm: float = 60.0
    #: A gap is mostly a blink or a short loss: the gaze target holds (docs/predictor.md).
    gap_fill: str = "hold"
    #: A pick is low-chance when this many stock pieces are present and each has an open matching cell.
    low_chance_pick_candidates: int = 4
    #: A place is low-chance when the held piece's type matches this many open cells (inclusive).
    low_chance_place_open: tuple[int, int] = (4, 6)

    def pick(self, state: GameState) -> PickContext:
        stock = [o for o in state.objects if o.kind == "stock" and o.present]
        cells = [o for o in state.objects if o.kind == "cell"]
        partners = tuple(tuple(c.id for c in cells if is_open_match(c, s.block_type)) for s in stock)
        return PickContext(tuple(s.id for s in stock), partners)

    def place(self, state: GameState, held_type: int) -> PlaceContext:
        cells = [o for o in state.objects if o.kind == "cell"]
        return PlaceContext(
            tuple(c.id for c in cells),
            tuple(c.block_type == held_type for c in cells),
            tuple(c.complete for c in cells),
        )

    def pick_is_low_chance(self, context: PickContext) -> bool:
        valid = sum(1 for p in context.partners if p)
        return len(context.candidates) == valid == self.low_chance_pick_candidates

    def place_is_low_chance(self, context: PlaceContext) -> bool:
        n_open = sum(1 for m, c in zip(context.matches, context.complete, strict=True) if m and not c)
        low, high = self.low_chance_place_open
        return low <= n_open <= high
