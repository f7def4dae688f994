"""Telling a hung role from a starved one, before the launcher kills it.

A heartbeat that arrives late is not enough: on a loaded machine a healthy role's heartbeat can be
seconds late while its main loop is fine. The launcher calls a role hung only on evidence:

- **its main loop stopped**: the role itself reports (``RoleStatus.loop_age_ms``) that its main
  loop has not checked in for longer than :func:`loop_limit_s` (``LOOP_HANG_FACTOR`` times
  ``hang_timeout_s``, at least ``LOOP_HANG_MIN_S``) plus an allowance for the load the machine
  shows (``LOAD_FACTOR`` times the worst scheduling lag recently seen by the launcher's own loop or
  by the role's heartbeat thread, ``RoleStatus.beat_lag_ms``). The heartbeat thread's lag does not
  show how starved the main thread is: beside two busy loops a live eye tracker's main loop at
  10x stood still for 1.56 s while its heartbeat thread woke within 7 ms, and was killed by the
  old limit of ``hang_timeout_s`` + allowance (1.41 s). A stopped process is caught by its state
  (below) within ``hang_timeout_s``, so the longer limit delays only a loop that hangs while its
  heartbeat thread lives;
- **it is stopped**: its heartbeat is silent for ``hang_timeout_s`` and the operating system says
  the process is stopped (SIGSTOP, a debugger): ``/proc/PID/stat`` state ``T`` or ``t``;
- **it is silent and idle**: no heartbeat for ``silent_limit_s`` (plus the allowance) and, where
  the operating system tells, the process used no CPU in that time. A process that is silent but
  runs is starved, not hung, up to ``BUSY_SILENT_LIMIT_S``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from runtime.bus import BEAT_LAG_WINDOW_S, RecentMax
from runtime.messages import RoleStatus

#: The allowance for load is this many times the worst scheduling lag seen recently.
LOAD_FACTOR = 4.0
#: A silent process that still uses CPU is called hung only after this long without a heartbeat.
BUSY_SILENT_LIMIT_S = 30.0
#: A main loop is hung when silent this many times ``hang_timeout_s`` (and at least LOOP_HANG_MIN_S).
LOOP_HANG_FACTOR = 5.0
LOOP_HANG_MIN_S = 5.0


def loop_limit_s(hang_timeout_s: float) -> float:
    """How long a main loop may stay silent, before the allowance for load, while its heartbeat runs."""
    return max(LOOP_HANG_MIN_S, LOOP_HANG_FACTOR * hang_timeout_s)


_PROC = Path("/proc")


@dataclass(frozen=True)
class ProcessSample:
    """What the operating system says of a process: its state letter and CPU time used so far."""

    state: str
    cpu_ns: int


def probe(pid: int) -> ProcessSample | None:
    """The process's state and CPU time from ``/proc``; None where there is no ``/proc`` or no pid."""
    try:
        stat = (_PROC / str(pid) / "stat").read_text()
    except OSError:
        return None
    # "pid (comm) S ..." where comm may hold spaces or parentheses: split after the last ")"
    fields = stat[stat.rindex(")") + 2 :].split()
    state = fields[0]
    cpu_ns = 0
    try:
        for task in (_PROC / str(pid) / "task").iterdir():
            cpu_ns += int((task / "schedstat").read_text().split()[0])
    except (OSError, ValueError, IndexError):
        ticks = os.sysconf("SC_CLK_TCK")
        cpu_ns = (int(fields[11]) + int(fields[12])) * 1_000_000_000 // ticks
    return ProcessSample(state, cpu_ns)


class HangJudge:
    """Decides, at each check of the launcher, whether a role hangs; ``None`` means it does not."""

    def __init__(self, hang_timeout_s: float, silent_limit_s: float | None = None) -> None:
        self.hang_timeout_s = hang_timeout_s
        self.silent_limit_s = silent_limit_s if silent_limit_s is not None else max(10.0, 10 * hang_timeout_s)
        self.machine_lag = RecentMax(BEAT_LAG_WINDOW_S)
        #: role → its CPU time when its current silence was first noticed (None: no /proc)
        self._silent_cpu_ns: dict[str, int | None] = {}

    def note_lag(self, lag_s: float, now: float) -> None:
        """A scheduling lag seen on this machine (the launcher's loop woke up this much late)."""
        self.machine_lag.add(lag_s, now)

    def allowance_s(self, status: RoleStatus | None, now: float) -> float:
        role_lag = status.beat_lag_ms / 1000 if status is not None else 0.0
        return LOAD_FACTOR * max(self.machine_lag.value(now), role_lag)

    def local(self, role: str, status: RoleStatus, silent_s: float, pid: int, now: float) -> str | None:
        """The verdict on a role this launcher started (its pid is known)."""
        self.machine_lag.add(status.beat_lag_ms / 1000, now)
        allowance = self.allowance_s(status, now)
        allowed_s = loop_limit_s(self.hang_timeout_s) + allowance
        if status.loop_age_ms > 1000 * allowed_s:
            return (
                f"main loop silent for {status.loop_age_ms} ms (allowed {allowed_s:.2f} s"
                f" with heartbeat lag {status.beat_lag_ms} ms)"
            )
        if silent_s <= self.hang_timeout_s:
            self._silent_cpu_ns.pop(role, None)
            return None
        sample = probe(pid)
        if sample is not None and sample.state in ("T", "t"):
            return f"stopped (process state {sample.state}), no heartbeat for {silent_s:.2f} s"
        since_cpu_ns = self._silent_cpu_ns.setdefault(role, sample.cpu_ns if sample else None)
        if silent_s <= self.silent_limit_s + allowance:
            return None
        ran = sample is not None and since_cpu_ns is not None and sample.cpu_ns > since_cpu_ns
        if ran and silent_s <= BUSY_SILENT_LIMIT_S + allowance:
            return None
        what = "ran but sent nothing" if ran else "used no CPU"
        return f"no heartbeat for {silent_s:.1f} s and the process {what}"

    def remote(self, status: RoleStatus | None, silent_s: float, now: float) -> str | None:
        """The verdict on a role on another PC: only its heartbeat tells."""
        limit = max(self.hang_timeout_s, 2.0) + self.allowance_s(status, now)
        if silent_s > limit:
            return f"no heartbeat for {silent_s:.1f} s (allowed {limit:.1f} s)"
        return None

    def forget(self, role: str) -> None:
        self._silent_cpu_ns.pop(role, None)
