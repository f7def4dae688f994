"""The actuated tip: never beyond its reach or speed, late by its latency, and the person always wins."""

from __future__ import annotations

import math

import pytest

from game.actuator import Actuator, ActuatorParams
from runtime.messages import AssistCommand, TipPosition

MS = 1_000_000
PARAMS = ActuatorParams(reach_mm=80.0, speed_mm_s=400.0, latency_ns=30 * MS)


def go(t_ns: int, target: tuple[float, float] | None, seq: int = 0) -> AssistCommand:
    return AssistCommand(
        t_ns=t_ns,
        seq=seq,
        trial=0,
        action="pick" if target else None,
        policy="obey",
        target_id="stock/1" if target else None,
        target_x_mm=target[0] if target else None,
        target_y_mm=target[1] if target else None,
    )


def tip(t_ns: int, x: float, y: float = 100.0, valid: bool = True) -> TipPosition:
    return TipPosition(t_ns=t_ns, x_mm=x, y_mm=y, z_mm=20.0, valid=valid)


def hand_path(t_ms: int) -> float:
    """A hand passing from x 0 to 400 mm in 2 s, and on (at 200 mm/s)."""
    return 0.2 * t_ms


def test_it_takes_the_tip_to_the_goal_once_within_reach_and_bounded() -> None:
    a = Actuator(PARAMS)
    a.command(go(0, (300.0, 100.0)), received_ns=0)
    last = None
    on_goal = []
    for t_ms in range(0, 1600, 8):  # 125 Hz
        robot = a.move(tip(t_ms * MS, hand_path(t_ms)))
        offset = math.hypot(robot.offset_x_mm, robot.offset_y_mm)
        assert offset <= PARAMS.reach_mm + 1e-9
        if last is not None:
            moved = math.hypot(robot.offset_x_mm - last[0], robot.offset_y_mm - last[1])
            assert moved <= PARAMS.speed_mm_s * 0.008 + 1e-9
        last = (robot.offset_x_mm, robot.offset_y_mm)
        if math.dist((robot.x_mm, robot.y_mm), (300.0, 100.0)) < 1e-6:
            on_goal.append(t_ms)
        if hand_path(t_ms) < 300 - 80:
            assert offset == 0  # not yet within reach: the robot waits for the hand
    # the effective tip is on the goal before the hand gets there (the hand arrives at 1500 ms)
    assert on_goal and on_goal[0] < 1500


def test_a_command_waits_for_the_latency() -> None:
    a = Actuator(PARAMS)
    a.command(go(100 * MS, (250.0, 100.0)), received_ns=100 * MS)
    assert a.move(tip(120 * MS, 200.0)).offset_x_mm == 0
    assert a.move(tip(129 * MS, 200.0)).offset_x_mm == 0
    moved = a.move(tip(138 * MS, 200.0))
    assert moved.offset_x_mm == pytest.approx(400.0 * 0.009)


def test_the_person_overrides_by_taking_the_goal_out_of_reach() -> None:
    a = Actuator(PARAMS)
    a.command(go(0, (300.0, 100.0)), received_ns=0)
    t = 0
    for t in range(0, 400, 8):  # hand at 260 mm: within reach, the robot pulls to 300
        robot = a.move(tip(t * MS, 260.0))
    assert robot.x_mm == pytest.approx(300.0) and not robot.yielded
    # the person resists: the hand moves away, beyond the reach of the goal
    for t in range(400, 1200, 8):
        robot = a.move(tip(t * MS, 260.0 - 0.2 * (t - 400)))
    assert robot.yielded and robot.goal_id is None
    assert robot.offset_x_mm == 0 and robot.x_mm == robot.hand_x_mm
    # and the robot stays yielded even when the hand comes back near the goal
    for t in range(1200, 2000, 8):
        robot = a.move(tip(t * MS, 280.0))
    assert robot.offset_x_mm == 0
    # until the next command
    a.command(go(2000 * MS, (300.0, 100.0), seq=1), received_ns=2000 * MS)
    for t in range(2000, 2400, 8):
        robot = a.move(tip(t * MS, 280.0))
    assert robot.x_mm == pytest.approx(300.0) and robot.command_seq == 1


def test_neutral_and_an_untracked_hand_return_the_tip_to_the_hand() -> None:
    a = Actuator(PARAMS)
    a.command(go(0, (300.0, 100.0)), received_ns=0)
    for t in range(0, 400, 8):
        robot = a.move(tip(t * MS, 260.0))
    a.command(go(400 * MS, None, seq=1), received_ns=400 * MS)
    for t in range(400, 800, 8):
        robot = a.move(tip(t * MS, 260.0))
    assert robot.offset_x_mm == 0 and robot.goal_id is None
    a.command(go(800 * MS, (300.0, 100.0), seq=2), received_ns=800 * MS)
    for t in range(800, 1200, 8):
        robot = a.move(tip(t * MS, 260.0, valid=False))
    assert robot.offset_x_mm == 0


def test_the_game_picks_with_the_effective_tip_and_publishes_both() -> None:
    from game.params import GameParams
    from game.runner import TrialRunner
    from runtime.messages import GameEvent, HandleEvent, RobotTip

    def play(actuated: bool) -> tuple[list[GameEvent], list[RobotTip]]:
        events: list[GameEvent] = []
        robots: list[RobotTip] = []
        run = TrialRunner(GameParams(), events.append, PARAMS if actuated else None, robots.append)
        run.start_trial(trial=0, seed=3, t_ns=0)
        assert run.engine is not None
        sx, sy = run.engine.layout.stock_centres_mm[1]
        hand = (sx + 70.0, sy)  # beyond the pick radius (45 mm), within the robot's reach (80 mm)
        command = AssistCommand(
            t_ns=5 * MS,
            trial=0,
            action="pick",
            policy="obey",
            target_id="stock/1",
            target_x_mm=sx,
            target_y_mm=sy,
        )
        run.feed([command], now_s=0.0, now_ns=6 * MS)
        for t_ms in range(10, 600, 8):
            run.feed(
                [TipPosition(t_ns=t_ms * MS, x_mm=hand[0], y_mm=hand[1], z_mm=20.0, valid=True)],
                now_s=t_ms / 1e3,
            )
        run.feed([HandleEvent(t_ns=590 * MS, device_t_ns=0, kind="trigger_down")], now_s=0.6)
        run.step(600 * MS)
        return events, robots

    events, robots = play(actuated=True)
    assert [e.object_id for e in events if e.kind == "pick"] == ["stock/1"]
    assert robots and robots[-1].hand_x_mm == pytest.approx(robots[-1].x_mm + 70.0)
    assert robots[-1].received_ns == 6 * MS and robots[-1].command_t_ns == 5 * MS
    events, robots = play(actuated=False)
    assert [e.kind for e in events if e.kind == "pick"] == [] and robots == []
