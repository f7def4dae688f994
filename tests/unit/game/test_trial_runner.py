"""The game role's trial runner: inputs from two streams with their own latencies give the same
events as long as the same samples arrive, however late the tip stream is behind the handle."""

from __future__ import annotations

from game.params import GameParams
from game.runner import HANDLE_HOLD_S, TrialRunner
from runtime.messages import GameEvent, HandleEvent, TipPosition

MS = 1_000_000
GRIP_NS = GameParams().gripper_ns


def tip(t_ns: int, at: tuple[float, float]) -> TipPosition:
    return TipPosition(t_ns=t_ns, x_mm=at[0], y_mm=at[1], z_mm=30.0, valid=True)


def press(t_ns: int, kind: str, seq: int) -> HandleEvent:
    return HandleEvent(t_ns=t_ns, seq=seq, device_t_ns=t_ns, kind=kind)  # type: ignore[arg-type]


def runner() -> tuple[TrialRunner, list[GameEvent]]:
    events: list[GameEvent] = []
    run = TrialRunner(GameParams(), events.append)
    run.start_trial(trial=0, seed=3, t_ns=0)
    return run, events


def kinds(events: list[GameEvent]) -> list[str]:
    return [e.kind for e in events if e.kind != "trial_start"]


def test_a_handle_event_waits_for_a_tip_seconds_behind_it_while_tips_keep_coming() -> None:
    run, events = runner()
    assert run.engine is not None
    stock, away = run.engine.layout.stock_centres_mm[0], (0.0, 0.0)
    run.feed([tip(10 * MS, away)], now_s=0.0)
    # The trigger is pulled at 100 ms with the tip on the stock piece, but fusion is far behind:
    # its samples of that moment arrive seconds (real) after the trigger does.
    run.feed([press(100 * MS, "trigger_down", 0)], now_s=0.01)
    for i in range(1, 40):  # tip samples stamped before the pull keep arriving, 0.1 s apart
        run.feed([tip((10 + i) * MS, away)], now_s=0.01 + 0.1 * i)
        assert kinds(events) == []
    run.feed([tip(90 * MS, stock), tip(100 * MS, stock)], now_s=4.2)
    assert kinds(events) == ["pick"]


def test_a_handle_event_is_applied_once_the_tip_stream_falls_silent() -> None:
    run, events = runner()
    assert run.engine is not None
    run.feed([tip(10 * MS, run.engine.layout.stock_centres_mm[1])], now_s=0.0)
    run.feed([press(100 * MS, "trigger_down", 0)], now_s=0.05)
    run.feed([], now_s=HANDLE_HOLD_S / 2)
    assert kinds(events) == []  # fusion may still deliver the pull's moment
    run.feed([], now_s=HANDLE_HOLD_S + 0.01)
    assert kinds(events) == ["pick"]  # with the tip last known


def test_with_no_tip_stream_a_handle_event_waits_for_it_to_start_then_is_applied() -> None:
    run, events = runner()
    run.feed([press(100 * MS, "trigger_down", 0)], now_s=0.0)
    run.feed([], now_s=HANDLE_HOLD_S / 2)
    assert len(run._held) == 1  # the tip stream may not have started yet
    run.feed([], now_s=HANDLE_HOLD_S + 0.01)
    assert [e.kind for e in events] == ["trial_start"]  # no tip known: nothing to pick, nothing held
    assert run._held == []


def test_a_press_before_the_first_tip_sample_is_decided_with_the_tip_of_its_moment() -> None:
    """A fast replay can deliver the first press before fusion's first tip: the press waits."""
    run, events = runner()
    assert run.engine is not None
    stock = run.engine.layout.stock_centres_mm[1]
    run.feed([press(100 * MS, "trigger_down", 0)], now_s=0.0)
    assert kinds(events) == []
    run.feed([tip(90 * MS, stock), tip(110 * MS, stock)], now_s=0.1)
    assert kinds(events) == ["pick"]


def matching_cell(run: TrialRunner) -> tuple[int, int]:
    """A stock type and an open cell its present piece fits as it lies."""
    engine = run.engine
    assert engine is not None
    for cell, (kind, orientation) in enumerate(
        zip(engine.setup.cell_types, engine.setup.cell_orientations, strict=True)
    ):
        if not engine.is_complete(cell) and engine.stock_orientation(kind) == orientation:
            return kind, cell
    raise AssertionError("no open cell fits a stock piece as it lies")


def test_a_release_while_closing_places_where_the_tip_is_when_the_gripper_has_closed() -> None:
    """The release takes effect when the gripper has closed, with the tip of that moment, even
    when the game's clock has run past it before fusion delivered that moment."""
    run, events = runner()
    engine = run.engine
    assert engine is not None
    kind, cell = matching_cell(run)
    stock, target = engine.layout.stock_centres_mm[kind], engine.layout.cell_centres_mm[cell]
    run.feed([tip(10 * MS, stock), press(20 * MS, "trigger_down", 0), tip(30 * MS, stock)], now_s=0.0)
    run.feed([press(40 * MS, "trigger_up", 1), tip(50 * MS, stock)], now_s=0.01)  # released while closing
    closed_ns = 20 * MS + GRIP_NS
    run.step(closed_ns + 500 * MS)  # the game's clock is past the closing; fusion is not
    assert kinds(events) == ["pick"]
    run.feed([tip(closed_ns - MS, target), tip(closed_ns + MS, stock)], now_s=0.03)
    released = [e for e in events if e.kind in ("place", "mismatch")]
    assert [(e.kind, e.t_ns, e.object_id) for e in released] == [("place", closed_ns, f"cell/{cell}")]


def test_with_the_tip_stream_silent_the_clock_finishes_the_gripper() -> None:
    run, _ = runner()
    engine = run.engine
    assert engine is not None
    stock = engine.layout.stock_centres_mm[0]
    run.feed([tip(10 * MS, stock), press(20 * MS, "trigger_down", 0), tip(30 * MS, stock)], now_s=0.0)
    run.step(20 * MS + GRIP_NS)
    assert engine.gripper == "closing"  # fusion is live: it has not yet told where the tip was then
    run.feed([], now_s=HANDLE_HOLD_S + 0.01)
    run.step(20 * MS + GRIP_NS)
    assert engine.gripper == "closed"
