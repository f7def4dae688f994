"""SIGKILL the recorder at random moments of a real session: every file it leaves is recovered into
a valid, indexed MCAP that an independent reader (Foxglove's @mcap/core) opens, and each kill loses
at most the last 250 ms of what the recorder had received (plus however late it was receiving)."""

from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

from runtime.recording import read_messages, read_metadata
from tests.support.roles import wait_for
from tests.support.sessions import REPO, running_session, watching_status

TOOL = REPO / "tools" / "mcap-check"
pytestmark = pytest.mark.slow


def test_random_recorder_kills_lose_at_most_250_ms(tmp_path: Path) -> None:
    rng = random.Random(2026)
    kills: list[int] = []
    opened: list[int] = []  # when each killed recorder said it was recording (its status's time)
    settings = (
        "session.time_scale=4",
        "session.adaptive_time_scale=false",  # times below are read at the configured scale
        "roles.recorder.restart=on-failure",
        "roles.recorder.max_restarts=5",
        "roles.recorder.backoff_s=0.05",
    )
    with running_session("configs/ci.yaml", tmp_path, *settings) as session:
        session.wait_for_file("00-trial1.mcap")
        clock, scale = session.clock, float(session.info["time_scale"])  # type: ignore[arg-type]
        with watching_status(session, "recorder") as statuses:
            for _ in range(3):
                time.sleep(rng.uniform(1.0, 4.0))
                pid = session.wait_pid("recorder")  # the restarted one may not be up yet

                # On a loaded machine a restart can take longer than the pause: a kill before the
                # new recorder has opened its segment leaves nothing to recover. Kill a recording one.
                def recording(pid: int = pid) -> list[int]:
                    return [s.t_ns for s in list(statuses) if s.pid == pid and s.detail == "recording 0"]

                wait_for(recording, 60, f"recorder {pid} to record")
                opened.append(recording()[0])
                kills.append(clock.now_ns())
                os.kill(pid, signal.SIGKILL)
        status, stderr = session.finish()
    assert status == 0, stderr[-3000:]
    files = sorted(session.session_json.parent.glob("00-trial1*.mcap"), key=lambda p: p.stat().st_mtime)
    assert len(files) == 4  # the first file and three segments
    recovered = [f for f in files if "blockcopy.recovery" in read_metadata(f)]
    assert len(recovered) == 3
    for path, killed_at, opened_at in zip(recovered, kills, opened, strict=True):
        records = list(read_messages(path))
        # a recorder killed before its first flush leaves an empty segment: it lost what it had
        # received since it said it was recording
        last = max((r.log_time_ns for r in records), default=opened_at)
        lost_ms = (killed_at - last) / scale / 1e6
        # The recorder flushes what it has received at least every 200 ms; what it had not yet
        # received is lost too. How late it was receiving, it says itself: the receive time minus
        # the sample's own time, over its last second (on a loaded machine this is not zero).
        recent = [r for r in records if r.log_time_ns > last - scale * 1e9]
        behind_ms = max(0.0, *((r.log_time_ns - r.message.t_ns) / scale / 1e6 for r in recent))
        print(f"{path.name}: {lost_ms:.0f} ms of data lost by the kill (receiving {behind_ms:.0f} ms late)")
        assert lost_ms < 250 + behind_ms, (
            f"{path.name}: lost {lost_ms:.0f} ms, receiving {behind_ms:.0f} ms late"
        )
    if shutil.which("node") and (TOOL / "node_modules").is_dir():
        for path in files:
            check = subprocess.run(
                ["node", str(TOOL / "check.mjs"), str(path)], capture_output=True, text=True
            )
            assert check.returncode == 0, (path.name, check.stderr)
