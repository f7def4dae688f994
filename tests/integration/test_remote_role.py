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
from tests.support.sessions import REPO, running_session

pytestmark = pytest.mark.slow


def test_remote_fusion_role_joins_the_session(tmp_path: Path) -> None:
    env = dict(os.environ, SDL_VIDEODRIVER="dummy")
    with running_session("configs/ci.yaml", tmp_path, "roles.fusion.launch=remote") as session:
        session_json = session.session_json
        time.sleep(1.0)
        assert not list(tmp_path.rglob("*.mcap")), "no trial may start before the remote role is ready"
        joined = subprocess.Popen(
            [sys.executable, "-m", "blockcopy.cli", "join", "fusion", str(session_json)], cwd=REPO, env=env
        )
        try:
            status, stderr = session.finish(timeout_s=120)
            assert status == 0, stderr[-3000:]
            assert "blockcopy join fusion" in stderr
            assert joined.wait(timeout=10) == 0
        finally:
            if joined.poll() is None:
                joined.kill()
    (path,) = tmp_path.rglob("*.mcap")
    msgs = list(read_messages(path))
    assert any(r.key.endswith("/fusion/gaze") for r in msgs)
    assert any(isinstance(r.message, GameEvent) and r.message.kind == "trial_complete" for r in msgs)
