"""SIGKILL the recorder at random moments of a real session: every file it leaves is recovered into
a valid, indexed MCAP that an independent reader (Foxglove's @mcap/core) opens, and each kill loses
at most the last 250 ms."""

from __future__ import annotations

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from runtime.clock import SessionClock
from runtime.recording import read_messages, read_metadata

REPO = Path(__file__).resolve().parents[2]
TOOL = REPO / "tools" / "mcap-check"
pytestmark = pytest.mark.slow


def recorder_pid(session_json: Path) -> int | None:
    out = subprocess.run(
        ["pgrep", "-f", f"runtime.role recorder {session_json}"], capture_output=True, text=True
    ).stdout.split()
    return int(out[0]) if len(out) == 1 else None


def test_random_recorder_kills_lose_at_most_250_ms(tmp_path: Path) -> None:
    rng = random.Random(2026)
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
            "session.time_scale=4",
            "--set",
            "roles.recorder.restart=on-failure",
            "--set",
            "roles.recorder.max_restarts=5",
            "--set",
            "roles.recorder.backoff_s=0.05",
        ],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    kills: list[int] = []
    try:
        deadline = time.monotonic() + 40
        while not list(tmp_path.rglob("00-trial1.mcap")):
            assert time.monotonic() < deadline and proc.poll() is None
            time.sleep(0.05)
        session_json = next(tmp_path.rglob("session.json"))
        info = json.loads(session_json.read_text())
        clock = SessionClock(info["epoch_ns"], info["time_scale"])
        for _ in range(3):
            time.sleep(rng.uniform(1.0, 4.0))
            pid = None
            while pid is None:  # the restarted recorder may not be up yet
                time.sleep(0.05)
                pid = recorder_pid(session_json)
            kills.append(clock.now_ns())
            os.kill(pid, signal.SIGKILL)
        _, stderr = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr[-3000:]
    session_dir = session_json.parent
    files = sorted(session_dir.glob("00-trial1*.mcap"), key=lambda p: p.stat().st_mtime)
    assert len(files) == 4  # the first file and three segments
    recovered = [f for f in files if "blockcopy.recovery" in read_metadata(f)]
    assert len(recovered) == 3
    for path, killed_at in zip(recovered, kills, strict=True):
        last = max(r.log_time_ns for r in read_messages(path))
        lost_ms = (killed_at - last) / info["time_scale"] / 1e6
        print(f"{path.name}: {lost_ms:.0f} ms of data lost by the kill")
        assert lost_ms < 250, f"{path.name}: lost {lost_ms:.0f} ms"
    if shutil.which("node") and (TOOL / "node_modules").is_dir():
        for path in files:
            check = subprocess.run(
                ["node", str(TOOL / "check.mjs"), str(path)], capture_output=True, text=True
            )
            assert check.returncode == 0, (path.name, check.stderr)
