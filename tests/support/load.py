"""Loading the machine for tests: CPU-bound neighbours, and starving one process of CPU."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest


@contextmanager
def busy_loops(n: int = 2) -> Iterator[list[subprocess.Popen[bytes]]]:
    """``n`` CPU-bound Python processes beside the test."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
    try:
        yield procs
    finally:
        for p in procs:
            p.kill()
            p.wait()


CGROUP_V1 = Path("/sys/fs/cgroup/cpu")
CGROUP_V2 = Path("/sys/fs/cgroup")


def _cpu_cgroup_root() -> tuple[Path, str] | None:
    """Where a CPU-limited cgroup can be made, and its version; None where it cannot."""
    if (CGROUP_V2 / "cgroup.controllers").exists():
        if "cpu" in (CGROUP_V2 / "cgroup.controllers").read_text().split():
            return CGROUP_V2, "v2"
        return None
    if (CGROUP_V1 / "cpu.cfs_quota_us").exists():
        return CGROUP_V1, "v1"
    return None


@contextmanager
def throttled(pid: int, quota_us: int = 5_000, period_us: int = 1_000_000) -> Iterator[None]:
    """Let ``pid`` run only ``quota_us`` of CPU per ``period_us`` (a cgroup CPU limit): alive and
    runnable, but starved, so its heartbeat comes seconds late. Skips the test where this machine
    offers no CPU cgroup to the test."""
    found = _cpu_cgroup_root()
    if found is None:
        pytest.skip("no writable CPU cgroup on this machine (needs cgroup v1 cpu or v2 cpu.max)")
    root, version = found
    group = root / f"blockcopy-test-{os.getpid()}"
    try:
        group.mkdir()
        if version == "v1":
            (group / "cpu.cfs_period_us").write_text(str(period_us))
            (group / "cpu.cfs_quota_us").write_text(str(quota_us))
        else:
            (group / "cpu.max").write_text(f"{quota_us} {period_us}")
        (group / "cgroup.procs").write_text(str(pid))
    except OSError as err:
        pytest.skip(f"cannot make a CPU-limited cgroup here: {err}")
    try:
        yield
    finally:
        with contextlib.suppress(OSError):
            (root / "cgroup.procs").write_text(str(pid))
        with contextlib.suppress(OSError):
            group.rmdir()


def session_pids(session_json: Path) -> list[int]:
    """The pids of every role process of the session whose ``session.json`` is given."""
    out = subprocess.run(
        ["pgrep", "-f", f"runtime.role .* {session_json}"], capture_output=True, text=True
    ).stdout.split()
    return [int(p) for p in out]
