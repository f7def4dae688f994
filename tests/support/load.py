"""Loading the machine for tests: CPU-bound neighbours, and starving one process of CPU."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

SPIN = "while True: pass"


@contextmanager
def busy_loops(n: int = 2, cpus: set[int] | None = None) -> Iterator[list[subprocess.Popen[bytes]]]:
    """``n`` CPU-bound Python processes beside the test (pinned to ``cpus`` if given)."""
    code = SPIN if cpus is None else f"import os\nos.sched_setaffinity(0, {sorted(cpus)!r})\n{SPIN}"
    procs = [subprocess.Popen([sys.executable, "-c", code]) for _ in range(n)]
    try:
        yield procs
    finally:
        for p in procs:
            p.kill()
            p.wait()


def threads_of(pid: int) -> list[int]:
    return [int(t.name) for t in Path(f"/proc/{pid}/task").iterdir()]


@contextmanager
def starved(pid: int, cpu: int = 0) -> Iterator[None]:
    """Every thread of ``pid`` on one CPU under the idle scheduling policy: it runs only when that
    CPU has nothing else to do (put busy loops there). Alive and runnable, but starved."""
    before = {tid: (os.sched_getaffinity(tid), os.sched_getscheduler(tid)) for tid in threads_of(pid)}
    try:
        for tid in before:
            os.sched_setaffinity(tid, {cpu})
            os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
        yield
    finally:
        for tid, (cpus, policy) in before.items():
            try:
                os.sched_setscheduler(tid, policy, os.sched_param(0))
                os.sched_setaffinity(tid, cpus)
            except ProcessLookupError:
                pass


def session_pids(session_json: Path) -> list[int]:
    """The pids of every role process of the session whose ``session.json`` is given."""
    out = subprocess.run(
        ["pgrep", "-f", f"runtime.role .* {session_json}"], capture_output=True, text=True
    ).stdout.split()
    return [int(p) for p in out]
