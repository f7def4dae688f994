"""A role started outside the launcher (as on another PC) with `blockcopy join`."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from runtime.messages import GameEvent
from runtime.recording import read_messages

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def test_remote_fusion_role_joins_the_session(tmp_path: Path) -> None:
    env = dict(os.environ, SDL_VIDEODRIVER="dummy")
    cli = [sys.executable, "-m", "runtime.cli"]
    session = subprocess.Popen(
        [
            *cli,
            "run",
            "configs/ci.yaml",
            "--out",
            str(tmp_path),
            "--no-view",
            "--set",
            "roles.fusion.launch=remote",
        ],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    joined = None
    try:
        deadline = time.monotonic() + 30
        while not list(tmp_path.rglob("session.json")):
            assert time.monotonic() < deadline and session.poll() is None
            time.sleep(0.05)
        session_json = next(tmp_path.rglob("session.json"))
        time.sleep(1.0)
        assert not list(tmp_path.rglob("*.mcap")), "no trial may start before the remote role is ready"
        joined = subprocess.Popen([*cli, "join", "fusion", str(session_json)], cwd=REPO, env=env)
        _, stderr = session.communicate(timeout=120)
        assert session.returncode == 0, stderr[-3000:]
        assert "blockcopy join fusion" in stderr
        assert joined.wait(timeout=10) == 0
    finally:
        for p in (session, joined):
            if p is not None and p.poll() is None:
                p.kill()
    (path,) = tmp_path.rglob("*.mcap")
    msgs = list(read_messages(path))
    assert any(r.key.endswith("/fusion/gaze") for r in msgs)
    assert any(isinstance(r.message, GameEvent) and r.message.kind == "trial_complete" for r in msgs)
