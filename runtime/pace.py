"""The pace of a simulated session: its time scale, lowered while the live loop falls behind.

A session at time scale N asks every role for N times the work of real time. A machine that cannot
do it (20x beside two busy loops on two cores: the session alone needs 1.6 cores at 20x,
``benchmarks/bench_session_cpu.py``) does not stop the session clock. The tip the game shows and
the picture the simulated participant acts on fall behind it instead, by seconds of real time and
so by a minute of session time at 20x, and a participant who waits that long for the game to show
their hand gives the plan up and starts again, over and over: the session stops placing.

So the launcher watches how far behind the session clock the game's newest tip, the
participant's newest picture of the game and the recorder's writing are (``RoleStatus.behind_ms``,
the most since each heartbeat), in real seconds. While one is more than its :data:`SLOW_S`
behind in :data:`SLOW_REPORTS` reports within :data:`SETTLE_S`, it lowers the time scale by
:data:`SLOW_FACTOR`, a step at most every :data:`SETTLE_S` and never below :data:`FLOOR`. After
:data:`FAST_AFTER_S` with every one below :data:`FAST_SHARE` of its limit, it raises it by
:data:`FAST_FACTOR`, up to the configured scale. A slower machine makes such a session slower,
not stuck.

Only sessions with the simulated participant change pace: a session with a person runs at the
configured scale (1x), and a replay keeps its speed. The change reaches every role as a
``time_scale`` control (:meth:`runtime.clock.SessionClock.set_rate`) and the recording as a
``time_scale`` session event; every time in the data stays session time.
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass, field

#: Real seconds behind the session clock above which the pace slows the session, per role read:
#: the game's newest tip, the participant's newest picture of the game, and the messages waiting
#: in the recorder's queue (a recorder may fall behind, but what it has not written by the end of
#: a trial the session waits for, and loses in a crash).
SLOW_S = {"game": 1.0, "participant": 1.0, "recorder": 3.0}
#: ... and below this share of it, for FAST_AFTER_S, it speeds it up again.
FAST_SHARE = 0.3
SLOW_FACTOR = 0.7
FAST_FACTOR = 1.25
#: Real seconds after a change before the next slowing (the roles' reports must show its effect).
SETTLE_S = 1.5
#: Reports over the limit within SETTLE_S that slow the session: a lag that lasts, not one late
#: picture (beside four busy loops a single report 0.5 s behind slowed a session that kept up; at
#: 20x a lag of 1 s is 20 session s, a third of the participant's patience, docs/performance.md).
SLOW_REPORTS = 3
FAST_AFTER_S = 4.0
#: The lowest time scale the pace sets (real time).
FLOOR = 1.0


@dataclass
class Pace:
    """Decides the time scale from the lags reported (:meth:`note`), at each :meth:`step`.

    ``nominal``: the configured time scale, the most the pace sets; ``enabled``: False keeps it.
    Times are monotonic real seconds. :meth:`note` runs on zenoh's thread (the launcher's status
    callback) while :meth:`step` runs on the launcher's: the reports are shared under a lock (an
    iteration over them while a report came in raised and ended a session).
    """

    nominal: float
    enabled: bool = True
    scale: float = field(init=False)
    _changed_at: float = field(default=float("-inf"), init=False)
    _since: float | None = field(default=None, init=False)  # the first step
    _recent: deque[tuple[float, float, str, float]] = field(default_factory=deque, init=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, init=False, repr=False)

    def __post_init__(self) -> None:
        self.scale = self.nominal
        self.enabled = self.enabled and self.nominal > FLOOR

    def note(self, role: str, behind_ms: int, now: float) -> None:
        """A role's reported lag (session ms), received at ``now``."""
        limit_s = SLOW_S.get(role)
        if self.enabled and limit_s is not None:
            behind_s = behind_ms / 1000 / self.scale
            with self._lock:
                self._recent.append((now, behind_s / limit_s, role, behind_s))

    def step(self, now: float) -> tuple[float, float, str] | None:
        """(old scale, new scale, why) when the scale should change now, else None."""
        if not self.enabled:
            return None
        if self._since is None:
            self._since = now
        with self._lock:
            while self._recent and self._recent[0][0] < now - FAST_AFTER_S:
                self._recent.popleft()
            recent = list(self._recent)
        if now - self._changed_at < SETTLE_S:
            return None
        over = [r for r in recent if r[0] >= now - SETTLE_S and r[1] > 1.0]
        worst = max(over, key=lambda r: r[1], default=None)
        if worst is not None and len(over) >= SLOW_REPORTS and self.scale > FLOOR:
            new, why = max(FLOOR, self.scale * SLOW_FACTOR), f"{worst[2]} {worst[3]:.2f} s behind"
        elif (
            self.scale < self.nominal
            and now - max(self._changed_at, self._since) >= FAST_AFTER_S
            and max((r[1] for r in recent), default=0.0) < FAST_SHARE
        ):
            new, why = min(self.nominal, self.scale * FAST_FACTOR), "every role keeping up"
        else:
            return None
        with self._lock:
            old, self.scale, self._changed_at = self.scale, round(new, 3), now
            self._recent.clear()
        return old, self.scale, why
