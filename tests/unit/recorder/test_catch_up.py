"""The recorder's catch-up at a trial's end: bounded when the game's stream stands still, ended by
stop, and never a silent main loop while it works (the supervisor killed a recorder that caught
up for 5.4 s as hung)."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

import recorder.role as recorder_role
from recorder.role import RateMeter, Recorder, catch_up
from runtime.bus import Bus, Inbox
from runtime.clock import SessionClock
from runtime.config import load_config
from runtime.messages import SessionControl
from runtime.role import RoleContext, SessionInfo

ROOT = Path(__file__).resolve().parents[3]


def recorder_in(tmp_path: Path) -> tuple[Recorder, RoleContext, Bus]:
    config = load_config(ROOT / "configs" / "ci.yaml")
    epoch_ns = time.time_ns()
    info = SessionInfo("catchup", epoch_ns, 1.0, (), str(tmp_path), config.to_json())
    ctx = RoleContext("recorder", info, config, SessionClock(epoch_ns))
    bus = Bus(ctx.bus_settings(), "recorder", ctx.clock, ctx.stop.loop_age_s)
    rec = Recorder(ctx)
    rec.open(SessionControl(t_ns=ctx.clock.now_ns(), command="prepare_trial", trial=1, trial_name="t"))
    rec.game_state_ns = ctx.clock.now_ns()  # a game state was written; the end is still ahead of it
    return rec, ctx, bus


def test_a_stream_that_stands_still_ends_the_catch_up_and_the_loop_stays_alive(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(recorder_role, "END_CATCH_UP_S", 1.0)
    rec, ctx, bus = recorder_in(tmp_path)
    ages: list[float] = []
    done = threading.Event()

    def watch() -> None:  # what the heartbeat would report, sampled while the catch-up works
        while not done.is_set():
            ages.append(bus.loop_age_s())
            time.sleep(0.02)

    ctx.stop.is_set()  # the main loop checks in, then the trial ends
    watcher = threading.Thread(target=watch)
    watcher.start()
    started = time.monotonic()
    try:
        catch_up(Inbox(), rec, RateMeter(ctx.clock), bus, rec.game_state_ns + 10**12, ctx.stop)  # type: ignore[operator]
    finally:
        done.set()
        watcher.join()
        rec.close()
    took = time.monotonic() - started
    assert 1.0 <= took < 3.0
    assert bus.counters["end_not_caught_up"] == 1
    assert len(ages) > 10 and max(ages) < 0.5  # a working catch-up is never a silent main loop


def test_stop_ends_the_catch_up_at_once(tmp_path: Path) -> None:
    rec, ctx, bus = recorder_in(tmp_path)
    ctx.stop.set()
    started = time.monotonic()
    catch_up(Inbox(), rec, RateMeter(ctx.clock), bus, rec.game_state_ns + 10**12, ctx.stop)  # type: ignore[operator]
    rec.close()
    assert time.monotonic() - started < 0.5
    assert bus.counters["end_not_caught_up"] == 0
