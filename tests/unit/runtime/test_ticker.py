"""The ticker: every tick once, in order, whether taken one by one or as the batches due at a wake."""

from __future__ import annotations

import itertools
import time

import pytest

from runtime.clock import (
    MAX_WAKE_S,
    MIN_WAKE_S,
    WAKE_LAG_S,
    ManualClock,
    SessionClock,
    Ticker,
    wake_interval_s,
)


def test_wait_many_gives_every_tick_once_and_batches_a_fast_device() -> None:
    clock = SessionClock(time.time_ns(), time_scale=20.0)
    ticker = Ticker(clock, rate_hz=120.0)  # 2,400 ticks a real second
    wakes: list[list[int]] = []
    woke: list[float] = []
    deadline = time.monotonic() + 0.5
    while time.monotonic() < deadline:
        wakes.append(ticker.wait_many(min_wake_s=0.002))
        woke.append(time.monotonic())
        assert clock.now_ns() >= wakes[-1][-1]  # nothing is given before it is due
    ticks = [t for batch in wakes for t in batch]
    start = ticks[0]
    assert ticks == [start + round(k * 1e9 / 120) for k in range(len(ticks))]  # none missed or repeated
    assert len(ticks) > 200
    assert len(wakes) <= len(ticks) / 2  # batched: at most one wake per 2 ms, not one per tick
    assert min(b - a for a, b in itertools.pairwise(woke)) >= 0.0019  # measured just after


def test_wait_many_at_a_slow_rate_is_wait() -> None:
    clock = ManualClock(t_ns=5)
    one, many = Ticker(clock, rate_hz=100.0), Ticker(ManualClock(t_ns=5), rate_hz=100.0)
    assert [one.wait() for _ in range(5)] == [t for _ in range(5) for t in many.wait_many()]


def test_the_wake_interval_bounds_the_session_time_a_tick_waits() -> None:
    assert wake_interval_s(1.0) == MAX_WAKE_S  # real time: 10 ms
    assert wake_interval_s(10.0) == pytest.approx(WAKE_LAG_S / 10)
    assert wake_interval_s(20.0) * 20 == pytest.approx(WAKE_LAG_S)  # 100 ms of session time
    assert wake_interval_s(1000.0) == MIN_WAKE_S
