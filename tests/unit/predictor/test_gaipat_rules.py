"""GAIPAT's candidate sets on hand-made states: figure-aware picks, buildable places, stacks."""

from __future__ import annotations

import json

import pytest

from predictor.candidates import NO_ORDER, BlockCopyRules
from predictor.episodes import rules_for
from predictor.errors import DatasetError
from predictor.gaipat_rules import CUBE_MM, GaipatRules
from predictor.rows import row_layout
from runtime.messages import GameObject, GameState

STEPS = [
    {"step": 0, "block": 0, "cell": "cell/0", "level": 0},
    {"step": 1, "block": 1, "cell": "cell/1", "level": 0},
    {"step": 2, "block": 2, "cell": "cell/2", "level": 1},  # on top of cell/1
    {"step": 3, "block": 3, "cell": "cell/3", "level": 0},
]
META = {"source": "gaipat", "steps": json.dumps(STEPS)}


def block(n: int, block_type: int, present: bool = True) -> GameObject:
    return GameObject(
        id=f"block/{n}", kind="stock", block_type=block_type, orientation=0,
        x_mm=50.0 * n, y_mm=20.0, size_mm=CUBE_MM, present=present,
    )  # fmt: skip


def cell(n: int, x_mm: float, block_type: int, complete: bool = False) -> GameObject:
    return GameObject(
        id=f"cell/{n}", kind="cell", block_type=block_type, orientation=0,
        x_mm=x_mm, y_mm=200.0, size_mm=CUBE_MM, complete=complete,
    )  # fmt: skip


def state(objects: list[GameObject]) -> GameState:
    return GameState(
        t_ns=0, seq=0, trial=0, running=True, objects=objects, held=None, gripper="open",
        gripper_progress=0.0, tip_x_mm=None, tip_y_mm=None, placed=1, to_place=4,
    )  # fmt: skip


@pytest.fixture
def start() -> GameState:
    return state(
        [
            block(0, 0, present=False),  # placed by the experimenter
            block(1, 2),
            block(2, 2),
            block(3, 4),
            block(9, 2),  # the figure does not use it
            cell(0, 300.0, 0, complete=True),
            cell(1, 400.0, 2),
            cell(2, 400.0, 2),  # same x, y as cell/1, one level up
            cell(3, 500.0, 4),
        ]
    )


def test_selected_from_metadata() -> None:
    assert isinstance(rules_for(META), GaipatRules)
    assert not isinstance(rules_for({"source": "batch"}), GaipatRules)
    with pytest.raises(DatasetError, match="steps"):
        rules_for({"source": "gaipat", "steps": "[{}]"})


def test_pick_candidates_are_the_blocks_the_figure_still_needs(start: GameState) -> None:
    ctx = GaipatRules.from_metadata(META).pick(start)
    assert ctx.candidates == ("block/1", "block/2", "block/3")
    # Matching destinations: buildable open cells of the block's type (cell/2 waits for cell/1).
    assert ctx.partners == (("cell/1",), ("cell/1",), ("cell/3",))


def test_place_candidates_are_the_lowest_open_cell_of_each_stack(start: GameState) -> None:
    rules = GaipatRules.from_metadata(META)
    ctx = rules.place(start, held_type=2)
    assert ctx.candidates == ("cell/1", "cell/3")
    assert ctx.matches == (True, False)
    assert not rules.place_is_low_chance(ctx)
    built = state([o if o.id != "cell/1" else cell(1, 400.0, 2, complete=True) for o in start.objects])
    assert rules.place(built, held_type=2).candidates == ("cell/2", "cell/3")


def test_the_order_of_steps_ranks_the_candidates(start: GameState) -> None:
    """Open steps: 1 (block/1 to cell/1, type 2), 2 (block/2 to cell/2, type 2), 3 (block/3 to
    cell/3, type 4). The metadata's order of steps does not matter, their ids do."""
    shuffled = {"source": "gaipat", "steps": json.dumps([STEPS[2], STEPS[0], STEPS[3], STEPS[1]])}
    for meta in (META, shuffled):
        rules = GaipatRules.from_metadata(meta)
        pick = rules.pick(start)
        assert pick.candidates == ("block/1", "block/2", "block/3")
        assert pick.step_rank == (0, 1, 2)  # block/1 is the next step's
        assert pick.type_rank == (0, 0, 2)  # block/2 has the next step's type too
        place = rules.place(start, held_type=2)
        assert place.candidates == ("cell/1", "cell/3")
        assert place.step_rank == (0, 2)
        assert place.type_rank == (0, 2)  # cell/3 takes no type-2 block: after the 2 that do


def test_rows_carry_the_ranks_and_a_task_without_order_none(start: GameState) -> None:
    pick = GaipatRules.from_metadata(META).pick(start)
    assert row_layout(pick, 1, 1) == (["block/2", "cell/1"], [1.0, 1.0, 0.0])
    place = GaipatRules.from_metadata(META).place(start, held_type=2)
    assert row_layout(place, 1, 0) == (["cell/3"], [0.0, 0.0, 2.0, 2.0])
    copy = BlockCopyRules().pick(start)
    assert row_layout(copy, 0, 1)[1][1:] == [NO_ORDER, NO_ORDER]
