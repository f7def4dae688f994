"""The block-copy rules, driven through the engine's public API with injected times."""

from __future__ import annotations

from collections import Counter

import pytest

from game.engine import BlockCopyGame, cell_id, stock_id
from game.params import GameParams
from runtime.messages import GameEvent, GameObject, GameState

GRIP_NS = GameParams().gripper_ns
Z_MM = 30.0


class Driver:
    """Plays the engine like a participant: moves the tip, pulls, turns and releases, with times."""

    def __init__(self, game: BlockCopyGame, t_ns: int = 0) -> None:
        self.game = game
        self.t_ns = t_ns
        self.events: list[GameEvent] = []
        self.handle_seq = 0

    def wait(self, dt_ns: int) -> None:
        self.t_ns += dt_ns
        self.events += self.game.step(self.t_ns)

    def move(self, x_mm: float, y_mm: float, z_mm: float = Z_MM) -> None:
        self.t_ns += 1_000_000
        self.events += self.game.set_tip(x_mm, y_mm, z_mm, self.t_ns)

    def press(self, kind: str) -> list[GameEvent]:
        self.t_ns += 1_000_000
        self.handle_seq += 1
        new = self.game.handle(kind, self.t_ns, self.handle_seq)  # type: ignore[arg-type]
        self.events += new
        return new

    def state(self) -> GameState:
        return self.game.state_message(self.t_ns)

    def obj(self, object_id: str) -> GameObject:
        return next(o for o in self.state().objects if o.id == object_id)

    def pick(self, block_type: int) -> None:
        self.move(*self.game.layout.stock_centres_mm[block_type])
        self.press("trigger_down")
        self.wait(GRIP_NS)

    def place(self, index: int) -> list[GameEvent]:
        self.move(*self.game.layout.cell_centres_mm[index])
        new = self.press("trigger_up")
        self.wait(GRIP_NS)
        return new


def started(seed: int = 7, **changes: float) -> Driver:
    game = BlockCopyGame(GameParams(**changes), seed=seed, trial=3)  # type: ignore[arg-type]
    driver = Driver(game)
    driver.events += game.start(0)
    return driver


def open_cells(state: GameState, block_type: int | None = None) -> list[GameObject]:
    return [
        o for o in state.objects if o.kind == "cell" and not o.complete and block_type in (None, o.block_type)
    ]


def cell_index(obj: GameObject) -> int:
    return int(obj.id.split("/")[1])


def test_same_seed_same_trial_different_seed_different_trial() -> None:
    a, b, c = (BlockCopyGame(GameParams(), seed=s) for s in (11, 11, 12))
    assert a.state_message(0) == b.state_message(0)
    assert a.setup != c.setup


def test_pattern_has_six_of_each_type_and_five_pre_completed() -> None:
    for seed in range(5):
        state = BlockCopyGame(GameParams(), seed=seed).state_message(0)
        cells = [o for o in state.objects if o.kind == "cell"]
        assert [o.id for o in cells] == [cell_id(i) for i in range(24)]
        assert Counter(o.block_type for o in cells) == {0: 6, 1: 6, 2: 6, 3: 6}
        assert sum(o.complete for o in cells) == 5
        assert (state.placed, state.to_place) == (0, 19)
        stock = [o for o in state.objects if o.kind == "stock"]
        assert [(o.id, o.block_type, o.present) for o in stock] == [(stock_id(t), t, True) for t in range(4)]


def test_start_emits_trial_start_and_input_before_it_is_ignored() -> None:
    game = BlockCopyGame(GameParams(), seed=1, trial=4)
    game.set_tip(*game.layout.stock_centres_mm[0], Z_MM, 0)
    assert game.handle("trigger_down", 1) == []
    assert [(e.kind, e.trial, e.t_ns, e.complete_cells) for e in game.start(5)] == [("trial_start", 4, 5, 5)]
    assert game.running


def test_full_scripted_game_reaches_trial_complete() -> None:
    driver = started(seed=3)
    while driver.game.running:
        state = driver.state()
        block_type = next(o.block_type for o in state.objects if o.kind == "stock" and o.present)
        driver.pick(block_type)
        held = driver.state().held
        assert held is not None and held.block_type == block_type
        target = open_cells(driver.state(), block_type)[0]
        for _ in range((target.orientation - held.orientation) % 4):
            driver.press("rotate")
        assert driver.place(cell_index(target))[0].kind == "place"
    kinds = Counter(e.kind for e in driver.events)
    assert kinds["pick"] == kinds["place"] == 19 and kinds["mismatch"] == 0
    last = driver.events[-1]
    assert (last.kind, last.complete_cells, last.placed) == ("trial_complete", 24, 19)
    state = driver.state()
    assert all(o.complete for o in state.objects if o.kind == "cell")
    assert not state.running and state.placed == 19
    assert not any(o.present for o in state.objects if o.kind == "stock")
    # Once complete, input does nothing.
    driver.move(*driver.game.layout.stock_centres_mm[0])
    assert driver.press("trigger_down") == []


def test_trial_complete_is_stamped_when_the_gripper_has_opened() -> None:
    driver = started(seed=5, rows=1, cols=4, pre_completed=3)
    (last,) = open_cells(driver.state())
    driver.pick(last.block_type)
    for _ in range((last.orientation - driver.game.held.orientation) % 4):  # type: ignore[union-attr]
        driver.press("rotate")
    (place,) = driver.place(cell_index(last))
    assert place.placed == 1 and place.complete_cells == 4
    assert driver.events[-1].kind == "trial_complete"
    assert driver.events[-1].t_ns == place.t_ns + GRIP_NS


def test_rotate_cycles_orientation_only_while_holding() -> None:
    driver = started()
    assert driver.press("rotate") == []  # nothing held
    driver.pick(0)
    start = driver.game.held.orientation  # type: ignore[union-attr]
    seen = []
    for _ in range(4):
        (event,) = driver.press("rotate")
        assert (event.kind, event.object_id, event.block_type) == ("rotate", "stock/0", 0)
        seen.append(event.orientation)
        assert driver.state().held.orientation == event.orientation  # type: ignore[union-attr]
    assert seen == [(start + k) % 4 for k in (1, 2, 3, 4)]


def test_mismatch_sends_the_piece_back_to_its_empty_slot() -> None:
    # The first seed whose type 1 has a single open cell: after the pick its slot stays empty.
    for seed in range(100):
        driver = started(seed=seed, rows=2, cols=4, pre_completed=4)
        targets = open_cells(driver.state(), 1)
        if len(targets) == 1:
            break
    (target,) = targets
    driver.pick(1)
    assert not driver.obj("stock/1").present
    held = driver.game.held
    assert held is not None
    if held.orientation == target.orientation:
        driver.press("rotate")
    wrong_orientation = driver.game.held.orientation  # type: ignore[union-attr]
    (event,) = driver.place(cell_index(target))
    assert (event.kind, event.object_id, event.placed) == ("mismatch", target.id, 0)
    assert not driver.obj(target.id).complete
    slot = driver.obj("stock/1")
    assert slot.present and slot.orientation == wrong_orientation
    assert driver.state().held is None and driver.state().gripper == "open"


def test_release_far_from_cells_or_on_complete_cell_is_a_mismatch() -> None:
    driver = started(seed=4)
    done = next(o for o in driver.state().objects if o.kind == "cell" and o.complete)
    driver.pick(done.block_type)
    for _ in range((done.orientation - driver.game.held.orientation) % 4):  # type: ignore[union-attr]
        driver.press("rotate")
    (event,) = driver.place(cell_index(done))
    assert (event.kind, event.object_id) == ("mismatch", done.id)
    driver.pick(0)
    refill = driver.obj("stock/0")
    assert refill.present  # default pattern: six cells of each type, so the slot was refilled
    driver.move(440.0, 10.0)  # workspace, between nothing
    assert [(e.kind, e.object_id) for e in driver.press("trigger_up")] == [("mismatch", None)]
    driver.wait(GRIP_NS)
    assert driver.obj("stock/0") == refill  # the slot was occupied: the returned piece is discarded


def test_tip_too_far_from_screen_neither_picks_nor_places() -> None:
    driver = started()
    driver.move(*driver.game.layout.stock_centres_mm[0], z_mm=151.0)
    assert driver.press("trigger_down") == []
    driver.move(*driver.game.layout.stock_centres_mm[0], z_mm=150.0)
    assert [e.kind for e in driver.press("trigger_down")] == ["pick"]
    driver.wait(GRIP_NS)
    target = open_cells(driver.state(), 0)[0]
    driver.move(*driver.game.layout.cell_centres_mm[cell_index(target)], z_mm=400.0)
    assert [e.kind for e in driver.press("trigger_up")] == ["mismatch"]


def test_pick_away_from_pieces_does_nothing() -> None:
    driver = started()
    x_mm, y_mm = driver.game.layout.stock_centres_mm[2]
    driver.move(x_mm + 46.0, y_mm)  # just outside the 45 mm pick radius
    assert driver.press("trigger_down") == []
    driver.wait(GRIP_NS * 2)
    state = driver.state()
    assert (state.gripper, state.held, state.gripper_progress) == ("open", None, 0.0)
    assert driver.press("trigger_up") == []
    driver.move(x_mm + 44.0, y_mm)
    (pick,) = driver.press("trigger_down")
    assert (pick.kind, pick.object_id, pick.handle_seq) == ("pick", "stock/2", driver.handle_seq)


def test_invalid_tip_cannot_pick() -> None:
    driver = started()
    x_mm, y_mm = driver.game.layout.stock_centres_mm[0]
    driver.game.set_tip(x_mm, y_mm, Z_MM, driver.t_ns, valid=False)
    assert driver.press("trigger_down") == []
    assert driver.state().tip_x_mm is None


def test_piece_is_held_only_once_the_gripper_has_closed() -> None:
    driver = started()
    driver.move(*driver.game.layout.stock_centres_mm[3])
    (pick,) = driver.press("trigger_down")
    orientation = driver.obj("stock/3").orientation
    assert pick.orientation == orientation
    driver.game.step(pick.t_ns + GRIP_NS // 2)
    half = driver.game.state_message(pick.t_ns + GRIP_NS // 2)
    assert (half.gripper, half.held) == ("closing", None)
    assert half.gripper_progress == pytest.approx(0.5)
    assert driver.press("trigger_down") == []  # already closing
    assert driver.press("rotate") == []  # nothing held yet
    driver.game.step(pick.t_ns + GRIP_NS - 1)
    assert driver.game.held is None
    driver.game.step(pick.t_ns + GRIP_NS)
    closed = driver.game.state_message(pick.t_ns + GRIP_NS)
    assert closed.gripper == "closed" and closed.gripper_progress == 1.0
    assert closed.held is not None and (closed.held.block_type, closed.held.orientation) == (3, orientation)


def test_release_while_closing_takes_effect_once_closed() -> None:
    driver = started()
    target = open_cells(driver.state(), 1)[0]
    driver.move(*driver.game.layout.stock_centres_mm[1])
    (pick,) = driver.press("trigger_down")
    driver.move(*driver.game.layout.cell_centres_mm[cell_index(target)])
    assert driver.press("trigger_up") == []
    release_seq = driver.handle_seq
    (late,) = driver.game.step(pick.t_ns + GRIP_NS)
    assert late.kind in ("place", "mismatch")
    assert (late.t_ns, late.handle_seq, late.object_id) == (pick.t_ns + GRIP_NS, release_seq, target.id)
    assert driver.game.gripper == "opening"


def test_place_completes_the_cell_when_the_gripper_has_opened() -> None:
    driver = started()
    target = open_cells(driver.state(), 2)[0]
    driver.pick(2)
    for _ in range((target.orientation - driver.game.held.orientation) % 4):  # type: ignore[union-attr]
        driver.press("rotate")
    driver.move(*driver.game.layout.cell_centres_mm[cell_index(target)])
    (place,) = driver.press("trigger_up")
    assert (place.kind, place.object_id, place.placed, place.complete_cells) == ("place", target.id, 1, 6)
    assert driver.press("rotate") == []  # opening: no more turns
    driver.game.step(place.t_ns + GRIP_NS - 1)
    assert not driver.game.is_complete(cell_index(target)) and driver.game.gripper == "opening"
    driver.game.step(place.t_ns + GRIP_NS)
    assert driver.game.is_complete(cell_index(target)) and driver.game.gripper == "open"
    assert driver.game.state_message(place.t_ns + GRIP_NS).placed == 1


def test_stock_slot_refills_while_more_cells_of_its_type_are_open() -> None:
    driver = started(seed=9)
    for _ in range(19):
        state = driver.state()
        candidates = [t for t in range(4) if open_cells(state, t)]
        block_type = min(candidates, key=lambda t: len(open_cells(state, t)))
        remaining = len(open_cells(state, block_type))
        driver.pick(block_type)
        assert driver.obj(stock_id(block_type)).present == (remaining > 1)
        target = open_cells(driver.state(), block_type)[0]
        for _ in range((target.orientation - driver.game.held.orientation) % 4):  # type: ignore[union-attr]
            driver.press("rotate")
        driver.place(cell_index(target))
        if remaining == 1:
            assert not driver.obj(stock_id(block_type)).present
            return
    pytest.fail("never emptied a slot")


def test_refills_are_random_but_reproducible() -> None:
    orientations = []
    for _ in range(2):
        driver = started(seed=21)
        seen = []
        for _ in range(4):
            driver.pick(0)
            seen.append(driver.obj("stock/0").orientation)
            driver.move(440.0, 10.0)
            driver.press("trigger_up")
            driver.wait(GRIP_NS)
        orientations.append(seen)
    assert orientations[0] == orientations[1]


def test_a_pause_holds_the_gripper_and_the_input_and_says_so() -> None:
    d = started()
    d.move(*d.game.layout.stock_centres_mm[0])
    d.press("trigger_down")
    d.wait(GRIP_NS // 2)
    d.events += d.game.pause(d.t_ns)
    held = d.state()
    assert held.paused and not held.running and held.gripper == "closing"
    d.wait(10 * GRIP_NS)
    assert d.press("trigger_up") == []  # ignored while paused
    assert d.state().gripper == "closing" and d.state().gripper_progress == held.gripper_progress
    d.events += d.game.resume(d.t_ns)
    assert not d.state().paused and d.state().running
    d.wait(GRIP_NS // 2 + 1_000_000)
    assert d.state().gripper == "closed" and d.state().held is not None
    assert [e.kind for e in d.events if e.kind in ("paused", "resumed")] == ["paused", "resumed"]
