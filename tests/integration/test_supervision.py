"""Supervision of real role processes: a killed role and a hung role are detected within 1 s and
restarted by policy; a killed recorder leaves a recoverable file and continues in a new segment."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from runtime.clock import SessionClock
from runtime.messages import GameEvent, SessionEvent
from runtime.recording import read_messages, read_metadata

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def role_pid(session_json: Path, role: str) -> int:
    out = subprocess.run(
        ["pgrep", "-f", f"runtime.role {role} {session_json}"], capture_output=True, text=True
    ).stdout.split()
    assert len(out) == 1, out
    return int(out[0])


def wait_for(predicate, timeout_s: float) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


def test_killed_hung_and_recorder_crash_are_survived(tmp_path: Path) -> None:
    env = dict(os.environ, SDL_VIDEODRIVER="dummy")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "runtime.cli",
            "run",
            "configs/ci.yaml",
            "--out",
            str(tmp_path),
            "--no-view",
            "--set",
            "session.time_scale=5",
            "--set",
            "roles.fusion.restart=on-failure",
            "--set",
            "roles.fusion.backoff_s=0.1",
            "--set",
            "roles.recorder.restart=on-failure",
            "--set",
            "roles.recorder.backoff_s=0.1",
        ],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        wait_for(lambda: list(tmp_path.rglob("00-trial1.mcap")), 40)
        session_json = next(tmp_path.rglob("session.json"))
        info = json.loads(session_json.read_text())
        clock = SessionClock(info["epoch_ns"], info["time_scale"])
        time.sleep(2)
        killed_at = clock.now_ns()
        os.kill(role_pid(session_json, "fusion"), signal.SIGKILL)
        time.sleep(3)
        stopped = role_pid(session_json, "fusion")
        hung_at = clock.now_ns()
        os.kill(stopped, signal.SIGSTOP)  # alive for the OS and zenoh, but silent: hung
        time.sleep(3)
        recorder_killed_at = clock.now_ns()
        os.kill(role_pid(session_json, "recorder"), signal.SIGKILL)
        _stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr[-3000:]
    session_dir = session_json.parent
    first, segment = session_dir / "00-trial1.mcap", session_dir / "00-trial1.seg1.mcap"
    assert first.exists() and segment.exists()
    assert (session_dir / "00-trial1.mcap.partial").exists()  # the crashed original, kept
    assert "blockcopy.recovery" in read_metadata(first)
    events = [r.message for p in (first, segment) for r in read_messages(p)]
    session_events = [e for e in events if isinstance(e, SessionEvent)]
    kinds = [(e.kind, e.role) for e in session_events]
    assert ("role_died", "fusion") in kinds and ("role_hung", "fusion") in kinds
    assert kinds.count(("role_restarted", "fusion")) == 2
    assert ("role_restarted", "recorder") in kinds
    died = next(e for e in session_events if e.kind == "role_died")
    hung = next(e for e in session_events if e.kind == "role_hung")
    scale = info["time_scale"]
    print(f"death detected after {(died.t_ns - killed_at) / scale / 1e6:.0f} ms")
    print(f"hang detected after {(hung.t_ns - hung_at) / scale / 1e6:.0f} ms")
    assert (died.t_ns - killed_at) / scale < 1e9, "death detected within 1 s"
    assert (hung.t_ns - hung_at) / scale < 1.5e9, "hang detected within 1 s (+ kill and report)"
    # what the crash lost: from the last message kept in the first file to the kill
    last_kept = max(r.log_time_ns for r in read_messages(first) if not isinstance(r.message, SessionEvent))
    lost_ms = (recorder_killed_at - last_kept) / scale / 1e6
    assert lost_ms < 250, f"lost {lost_ms:.0f} ms"
    game_events = [e for e in events if isinstance(e, GameEvent)]
    assert any(e.kind == "trial_complete" and e.complete_cells == 24 for e in game_events)
