"""The launcher's hang judge on real processes: a stopped one is hung, a silent but running one is
load, and a main loop is allowed more when the machine shows lag."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Iterator

import pytest

from runtime.messages import RoleStatus
from runtime.supervision import HangJudge


def status(loop_age_ms: int = 0, beat_lag_ms: int = 0) -> RoleStatus:
    return RoleStatus(
        t_ns=0, role="fusion", pid=1, state="running", loop_age_ms=loop_age_ms, beat_lag_ms=beat_lag_ms
    )


@pytest.fixture
def child() -> Iterator[subprocess.Popen[bytes]]:
    """A process asleep: it has finished starting (which uses CPU) before the test looks at it."""
    p = subprocess.Popen(
        [sys.executable, "-c", "import time; print('asleep', flush=True); time.sleep(60)"],
        stdout=subprocess.PIPE,
    )
    assert p.stdout is not None and p.stdout.readline() == b"asleep\n"
    yield p
    p.kill()
    p.wait()
    p.stdout.close()


def test_a_stopped_process_is_hung_a_sleeping_one_is_not(child: subprocess.Popen[bytes]) -> None:
    judge = HangJudge(hang_timeout_s=1.0)
    assert judge.local("fusion", status(), silent_s=1.5, pid=child.pid, now=100.0) is None
    os.kill(child.pid, signal.SIGSTOP)
    os.waitpid(child.pid, os.WUNTRACED)  # a signal is delivered asynchronously: wait until it stopped
    try:
        verdict = judge.local("fusion", status(), silent_s=1.5, pid=child.pid, now=100.5)
    finally:
        os.kill(child.pid, signal.SIGCONT)
    assert verdict is not None and "stopped" in verdict


def test_a_silent_process_is_hung_only_after_the_silent_limit(child: subprocess.Popen[bytes]) -> None:
    judge = HangJudge(hang_timeout_s=1.0)
    assert judge.local("fusion", status(), silent_s=5.0, pid=child.pid, now=100.0) is None
    verdict = judge.local("fusion", status(), silent_s=11.0, pid=child.pid, now=106.0)
    assert verdict is not None and "used no CPU" in verdict  # a sleeping child uses none


def test_the_loop_age_limit_grows_with_the_lag_the_machine_shows() -> None:
    quiet, busy = HangJudge(hang_timeout_s=1.0), HangJudge(hang_timeout_s=1.0)
    # a live eye tracker's loop stood still 1.56 s beside two busy loops, its heartbeat 7 ms late
    assert quiet.local("eyetracker", status(1556, 7), silent_s=0.2, pid=os.getpid(), now=0.0) is None
    assert quiet.local("fusion", status(loop_age_ms=5100), silent_s=0.2, pid=os.getpid(), now=0.0) is not None
    busy.note_lag(0.5, now=0.0)  # the launcher's own loop woke 0.5 s late: allow 5 + 4 x 0.5 s
    assert busy.local("fusion", status(loop_age_ms=6900), silent_s=0.2, pid=os.getpid(), now=0.0) is None
    assert busy.local("fusion", status(loop_age_ms=7100), silent_s=0.2, pid=os.getpid(), now=0.0) is not None
    assert busy.local("fusion", status(loop_age_ms=5100), silent_s=0.2, pid=os.getpid(), now=20.0) is not None
    # a longer hang timeout scales the loop's limit
    slow = HangJudge(hang_timeout_s=2.0)
    assert slow.local("fusion", status(loop_age_ms=9900), silent_s=0.2, pid=os.getpid(), now=0.0) is None
