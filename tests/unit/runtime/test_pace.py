"""The pace: a session clock that changes rate without a jump, and the decisions that change it."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

from runtime.clock import SessionClock, Ticker
from runtime.config import load_config
from runtime.pace import FAST_AFTER_S, FLOOR, SETTLE_S, SLOW_FACTOR, SLOW_REPORTS, Pace
from runtime.role import SessionInfo, make_context, write_pace

S = 1_000_000_000
REPO = Path(__file__).resolve().parents[3]


def test_a_rescaled_clock_goes_on_from_where_it_was_at_the_new_rate() -> None:
    host = [100 * S]
    launcher = SessionClock(epoch_ns=0, time_scale=20.0, source_ns=lambda: host[0])
    role = SessionClock(epoch_ns=0, time_scale=20.0, source_ns=lambda: host[0])
    assert launcher.now_ns() == 2000 * S
    epoch = launcher.rescale(10.0)
    assert launcher.now_ns() == 2000 * S  # no jump
    assert role.now_ns() == 2000 * S  # the role reads the old rate until the message comes ...
    role.set_rate(epoch, 10.0)
    host[0] += S
    assert launcher.now_ns() == 2010 * S  # 10 session s a real second
    assert role.now_ns() == launcher.now_ns()  # ... and then reads as the launcher does
    host[0] += S // 2
    assert role.to_host_ns(role.now_ns()) == host[0]


def test_a_slower_rate_taken_late_holds_the_clock_instead_of_going_back() -> None:
    host = [100 * S]
    launcher = SessionClock(epoch_ns=0, time_scale=20.0, source_ns=lambda: host[0])
    role = SessionClock(epoch_ns=0, time_scale=20.0, source_ns=lambda: host[0])
    epoch = launcher.rescale(10.0)
    host[0] += S // 10  # the role has run 0.1 s at the old rate before the change reaches it
    late = role.now_ns()
    assert late == 2002 * S
    role.set_rate(epoch, 10.0)
    assert role.now_ns() == late  # held: 2001 s by the new rate
    host[0] += S // 10
    assert role.now_ns() == late == launcher.now_ns()  # caught up: the same clock again
    host[0] += S // 10
    assert role.now_ns() == launcher.now_ns() > late


def test_a_ticker_keeps_its_ticks_across_a_change_of_rate() -> None:
    clock = SessionClock(time.time_ns(), time_scale=20.0)
    ticker = Ticker(clock, rate_hz=100.0)
    ticks = [t for _ in range(40) for t in ticker.wait_many(min_wake_s=0.002)]
    clock.rescale(5.0)
    start = time.monotonic()
    while time.monotonic() - start < 0.2:
        ticks += ticker.wait_many(min_wake_s=0.002)
        assert clock.now_ns() >= ticks[-1]  # nothing given before it is due at the new rate
    assert ticks == [ticks[0] + k * 10_000_000 for k in range(len(ticks))]


def lagging(pace: Pace, behind_s: float, start: float, seconds: float) -> float:
    """Report the game ``behind_s`` real seconds behind every 0.2 s; step the pace every 20 ms."""
    now = start
    while now < start + seconds:
        if round(now * 50) % 10 == 0:
            pace.note("game", round(behind_s * pace.scale * 1000), now)
        pace.step(now)
        now += 0.02
    return now


def test_the_pace_slows_a_session_that_falls_behind_and_speeds_it_up_again() -> None:
    pace = Pace(20.0)
    now = lagging(pace, 0.05, 0.0, 10.0)
    assert pace.scale == 20.0  # keeping up: no change
    now = lagging(pace, 2.0, now, SETTLE_S * 0.9)
    assert pace.scale == 20.0 * SLOW_FACTOR  # one step, then it waits to see the effect
    now = lagging(pace, 2.0, now, 60.0)
    assert pace.scale == FLOOR  # never below real time
    now = lagging(pace, 0.5, now, 30.0)
    assert pace.scale == FLOOR  # between the thresholds: kept
    now = lagging(pace, 0.05, now, FAST_AFTER_S * 0.9)
    assert pace.scale == FLOOR  # not at once
    lagging(pace, 0.05, now, 120.0)
    assert pace.scale == 20.0  # back to the configured scale, and no further


def test_the_pace_reads_the_live_loop_and_the_recorder_and_keeps_a_real_time_session() -> None:
    pace = Pace(20.0)
    for k in range(500):
        pace.note("eyetracker", 60_000, k * 0.02)  # a device's own lag shows in the game's tip
        pace.note("recorder", 40_000, k * 0.02)  # 2 s of real time behind: within its limit
        assert pace.step(k * 0.02) is None
    pace.note("game", 40_000, 8.0)  # one late picture (2 s) is a scheduling spike, not a lag
    assert pace.step(8.0) is None
    for k in range(SLOW_REPORTS):  # the recorder 5 s behind, report after report: the end of the
        pace.note("recorder", 100_000, 10.2 + 0.2 * k)  # trial would wait for it
    assert pace.step(10.2 + 0.2 * k) == (20.0, 14.0, "recorder 5.00 s behind")
    people = Pace(1.0)
    for k in range(500):
        people.note("game", 60_000, k * 0.02)
        assert people.step(k * 0.02) is None
    off = Pace(20.0, enabled=False)
    off.note("game", 60_000, 0.0)
    assert off.step(10.0) is None and off.scale == 20.0


def test_a_role_started_after_a_change_starts_on_the_clock_in_force(tmp_path: Path) -> None:
    config = load_config(REPO / "configs" / "ci.yaml", [])
    info = SessionInfo("pace-test", 1_000 * S, 20.0, ("tcp/127.0.0.1:7447",), str(tmp_path), config.to_json())
    launcher = SessionClock(info.epoch_ns, info.time_scale)
    assert make_context("game", info).clock.time_scale == 20.0  # no change yet: session.json's rate
    epoch = launcher.rescale(7.0)
    write_pace(tmp_path, epoch, 7.0)
    clock = make_context("game", info).clock
    assert (clock.epoch_ns, clock.time_scale) == (epoch, 7.0)
    assert abs(clock.now_ns() - launcher.now_ns()) < 7 * 50_000_000  # within 50 ms of real time
    assert json.loads(SessionInfo.from_json(info.to_json()).to_json())["time_scale"] == 20.0


def test_reports_coming_in_on_another_thread_never_break_a_step() -> None:
    """The launcher's status callback (zenoh's thread) notes while its main loop steps."""
    pace = Pace(20.0)
    stop = threading.Event()

    def report() -> None:
        while not stop.is_set():
            pace.note("game", 5_000, time.monotonic())  # 0.25 s behind: no change
            time.sleep(0.0001)  # far more often than the heartbeats (0.2 s a role)

    reporter = threading.Thread(target=report)
    reporter.start()
    try:
        deadline = time.monotonic() + 1.0
        steps = 0
        while time.monotonic() < deadline:
            pace.step(time.monotonic() + SETTLE_S)  # past the settling time: every step reads them all
            steps += 1
    finally:
        stop.set()
        reporter.join()
    assert steps > 20 and pace.scale == 20.0
