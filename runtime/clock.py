"""The session clock: one time base, started by the launcher and shared by every process.

Session time is ``(source_ns() + offset_ns - epoch_ns) * time_scale``: at ``time_scale`` N the
session runs N times faster than real time while every rate stays nominal in session time. The
source is injected, so tests, replay and the batch simulator control time. ``offset_ns`` is this
host's clock offset from the launcher's host (0 on that host); :mod:`runtime.clocksync` measures it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

#: The largest correction back (host ns) that :meth:`SessionClock.set_offset` absorbs by holding the
#: clock until it has caught up; a larger one (the first sync of a host whose clock is far off) is a
#: step back.
MAX_HOLD_NS = 100_000_000
_NEVER = -(2**63)


@dataclass
class SessionClock:
    """Maps a host clock (``time.time_ns`` by default) to session nanoseconds.

    ``offset_ns`` is added to the source to read the launcher host's clock: the bus measures it
    every few seconds and applies it with :meth:`set_offset`. :meth:`now_ns` never goes back, in
    any thread: a re-measured offset a little smaller than the last (the measurement's jitter on
    a loaded machine, a few ms) holds the clock until it has caught up, so what is stamped later
    never reads earlier (a recording's log times stay in the order the samples came).
    """

    epoch_ns: int
    time_scale: float = 1.0
    source_ns: Callable[[], int] = field(default=time.time_ns)
    offset_ns: int = 0
    _floor_ns: int = field(default=_NEVER, init=False, repr=False, compare=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, init=False, repr=False, compare=False)
    # (epoch_ns, time_scale) as one value, read in one step: a reader between the two fields of a
    # change would see a new epoch at the old scale, a jump ahead the clock would then hold at
    _rate: tuple[int, float] = field(default=(0, 1.0), init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self._rate = (self.epoch_ns, self.time_scale)

    def now_ns(self) -> int:
        epoch_ns, scale = self._rate
        t = int((self.source_ns() + self.offset_ns - epoch_ns) * scale)
        with self._lock:
            if t < self._floor_ns:
                return self._floor_ns
            self._floor_ns = t
        return t

    def set_offset(self, offset_ns: int) -> None:
        """Apply a measured offset: a correction back by up to :data:`MAX_HOLD_NS` holds the clock
        (above), a larger one steps it back."""
        with self._lock:
            if self.offset_ns - offset_ns > MAX_HOLD_NS:
                self._floor_ns = _NEVER
            self.offset_ns = offset_ns

    def rescale(self, time_scale: float) -> int:
        """Run at ``time_scale`` from now on, the session time going on from where it is; return
        the new epoch (:meth:`set_rate` on every other clock of the session makes the same change).
        The launcher's pace (:mod:`runtime.pace`) does this on its own clock."""
        with self._lock:
            host_ns = self.source_ns() + self.offset_ns
            old_epoch_ns, old_scale = self._rate
            epoch_ns = host_ns - round((host_ns - old_epoch_ns) * old_scale / time_scale)
        self.set_rate(epoch_ns, time_scale)
        return epoch_ns

    def set_rate(self, epoch_ns: int, time_scale: float) -> None:
        """Take the launcher's new epoch and scale (:meth:`rescale`). Applied after the launcher's
        change (a message takes its time), a slower rate would read earlier than the old one
        did: the clock holds until it has caught up, as for a re-measured offset."""
        with self._lock:
            self._rate = (epoch_ns, time_scale)
            self.epoch_ns, self.time_scale = epoch_ns, time_scale

    def to_host_ns(self, session_ns: int) -> int:
        """The local source's reading at session time ``session_ns``."""
        epoch_ns, scale = self._rate
        return epoch_ns - self.offset_ns + int(session_ns / scale)

    def sleep_until(self, session_ns: int) -> None:
        """Sleep until the session clock reads ``session_ns`` (returns at once if it has); a
        change of rate while asleep (:meth:`set_rate`) is taken into account within 0.1 s."""
        rate = self._rate
        end_s = time.monotonic() + (self.to_host_ns(session_ns) - self.source_ns()) / 1e9
        while (left_s := end_s - time.monotonic()) > 0:
            time.sleep(min(left_s, 0.1))
            if self._rate is not rate:
                rate = self._rate
                end_s = time.monotonic() + (self.to_host_ns(session_ns) - self.source_ns()) / 1e9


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


#: The real time between two wakes of :meth:`Ticker.wait_many` lies between these: a device
#: faster than that in real time (120 Hz at 20x is 2,400 Hz) computes and publishes the ticks due
#: since as one batch. A wake costs about as much as one tick (numpy's and zenoh's cost per call),
#: so at 2 ms a wake the two simulated devices alone needed most of a core at any time scale.
MIN_WAKE_S = 0.002
MAX_WAKE_S = 0.01
#: The session time a tick may wait for its wake, which sets the interval between the bounds:
#: 100 ms at 10x and above (10 ms, 5 ms a wake), 10 ms of real time at 1x.
WAKE_LAG_S = 0.1


def wake_interval_s(time_scale: float) -> float:
    """The real seconds between two wakes of a ticker at ``time_scale``."""
    return min(MAX_WAKE_S, max(MIN_WAKE_S, WAKE_LAG_S / time_scale))


class Ticker:
    """Fires at a fixed session-time rate without drift: tick k is at ``start + k / rate``."""

    def __init__(self, clock: SessionClock | ManualClock, rate_hz: float, start_ns: int | None = None):
        self._clock = clock
        self._period_ns = 1e9 / rate_hz
        self._start_ns = clock.now_ns() if start_ns is None else start_ns
        self._k = 0
        self._woke_s: float | None = None  # monotonic, the last return of wait_many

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
        self._skip_if_stalled()
        t = self.next_ns
        self._clock.sleep_until(t)
        self._k += 1
        return t

    def wait_many(self, min_wake_s: float | None = None, limit: int = 256) -> list[int]:
        """Sleep until the next tick, and at least ``min_wake_s`` of real time since the last
        return (:func:`wake_interval_s` of the clock's time scale unless given); return the
        session times of every tick due by then (at least one, at most ``limit``), in order, as
        :meth:`wait` one by one would have. A device that computes and publishes them together
        pays its cost per call once per wake, not once per tick: below ``1 / min_wake_s`` ticks
        per real second each wake has one."""
        if min_wake_s is None:
            min_wake_s = wake_interval_s(self._clock.time_scale)
        self._skip_if_stalled()
        if self._woke_s is not None and isinstance(self._clock, SessionClock):
            delay_s = self._woke_s + min_wake_s - time.monotonic()
            if delay_s > 0:
                time.sleep(delay_s)
        self._clock.sleep_until(self.next_ns)
        now = self._clock.now_ns()
        ticks = [self.next_ns]
        self._k += 1
        while len(ticks) < limit and self.next_ns <= now:
            ticks.append(self.next_ns)
            self._k += 1
        self._woke_s = time.monotonic()
        return ticks

    def _skip_if_stalled(self) -> None:
        now = self._clock.now_ns()
        if now - self.next_ns > self.MAX_CATCH_UP_NS * max(1.0, self._clock.time_scale):
            self._k = int((now - self._start_ns) / self._period_ns)
