"""The session clock: one time base, started by the launcher and shared by every process.

Session time is ``(source_ns() + offset_ns - epoch_ns) * time_scale``: at ``time_scale`` N the
session runs N times faster than real time while every rate stays nominal in session time. The
source is injected, so tests, replay and the batch simulator control time. ``offset_ns`` is this
host's clock offset from the launcher's host (0 on that host); :mod:`runtime.clocksync` measures it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field


@dataclass
class SessionClock:
    """Maps a host clock (``time.time_ns`` by default) to session nanoseconds.

    ``offset_ns`` is added to the source to read the launcher host's clock: the bus measures and
    sets it (one int assignment, so other threads see the old or the new value, never a mix).
    """

    epoch_ns: int
    time_scale: float = 1.0
    source_ns: Callable[[], int] = field(default=time.time_ns)
    offset_ns: int = 0

    def now_ns(self) -> int:
        return int((self.source_ns() + self.offset_ns - self.epoch_ns) * self.time_scale)

    def to_host_ns(self, session_ns: int) -> int:
        """The local source's reading at session time ``session_ns``."""
        return self.epoch_ns - self.offset_ns + int(session_ns / self.time_scale)

    def sleep_until(self, session_ns: int) -> None:
        """Sleep until the session clock reads ``session_ns`` (returns at once if it has)."""
        delay_s = (self.to_host_ns(session_ns) - self.source_ns()) / 1e9
        if delay_s > 0:
            time.sleep(delay_s)


@dataclass
class ManualClock:
    """A clock that moves only when told: for the batch simulator and tests."""

    t_ns: int = 0
    time_scale: float = 1.0

    def now_ns(self) -> int:
        return self.t_ns

    def sleep_until(self, session_ns: int) -> None:
        self.t_ns = max(self.t_ns, session_ns)

    def advance(self, dt_ns: int) -> None:
        self.t_ns += dt_ns


class Ticker:
    """Fires at a fixed session-time rate without drift: tick k is at ``start + k / rate``."""

    def __init__(self, clock: SessionClock | ManualClock, rate_hz: float, start_ns: int | None = None):
        self._clock = clock
        self._period_ns = 1e9 / rate_hz
        self._start_ns = clock.now_ns() if start_ns is None else start_ns
        self._k = 0

    @property
    def next_ns(self) -> int:
        return self._start_ns + round(self._k * self._period_ns)

    #: A process later than this (real time, in ns) skips the missed ticks instead of catching up.
    MAX_CATCH_UP_NS = 5_000_000_000

    def wait(self) -> int:
        """Sleep until the next tick; return its session time. A process that fell behind (the OS
        did not run it in time) catches up tick by tick, so the count stays nominal; one that
        stalled for over five seconds of real time skips the missed ticks instead. (Real time: at
        10x a loaded machine easily leaves a process half a second behind, five session-seconds.)"""
        now = self._clock.now_ns()
        if now - self.next_ns > self.MAX_CATCH_UP_NS * max(1.0, self._clock.time_scale):
            self._k = int((now - self._start_ns) / self._period_ns)
        t = self.next_ns
        self._clock.sleep_until(t)
        self._k += 1
        return t
