"""Start-up on a loaded machine: ``session.startup_timeout_s`` bounds a start-up standing still,
not a slow one. Roles still importing on a starved machine are waited for; a role that reports but
never gets ready (no Motive answering) fails the session that long after its first report."""

from __future__ import annotations

import os
import socket
import subprocess
import time
from pathlib import Path

import pytest

from tests.support.load import busy_loops
from tests.support.sessions import REPO, cli, run_args, run_session

pytestmark = pytest.mark.slow

SHORT = ("game.rows=2", "game.cols=4", "game.pre_completed=6")
#: Shorter than the roles take to start beside two busy loops (eight processes importing numpy,
#: scikit-learn, pygame and zenoh at once on two shared cores: 2.5 s at the fastest measured), so a
#: bound on the start-up's length would fail; longer than a started role takes to get ready.
STARTUP_S = 1.5


def test_a_slow_start_up_is_waited_for(tmp_path: Path) -> None:
    out = tmp_path / "out"
    settings = (*SHORT, f"session.startup_timeout_s={STARTUP_S}")
    with busy_loops(2):
        t0 = time.monotonic()
        proc = subprocess.Popen(
            cli(*run_args("configs/ci.yaml", out, *settings)),
            cwd=REPO,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=dict(os.environ, SDL_VIDEODRIVER="dummy"),
        )
        first_file_s = None
        while proc.poll() is None and first_file_s is None:
            if any(out.rglob("*.mcap")):  # the recorder opens the file once every role is ready
                first_file_s = time.monotonic() - t0
            time.sleep(0.05)
        _, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr[-3000:]
    assert first_file_s is not None
    # The premise: start-up took longer than the timeout, which a bound on its length would fail.
    assert first_file_s > STARTUP_S, f"start-up took only {first_file_s:.1f} s: load the machine more"


def test_a_role_that_reports_but_never_gets_ready_ends_the_session(tmp_path: Path) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as nobody:  # a port no Motive answers on
        nobody.bind(("127.0.0.1", 0))
        port = nobody.getsockname()[1]
        t0 = time.monotonic()
        result = run_session(
            "configs/natnet-only.yaml",
            tmp_path / "out",
            f"roles.optitrack.natnet.command_port={port}",
            "roles.optitrack.natnet.data_port=0",
            f"session.startup_timeout_s={STARTUP_S}",
            timeout=300,
        )
        took_s = time.monotonic() - t0
    assert result.returncode != 0
    assert f"timed out after {STARTUP_S:.0f} s without progress waiting for every role" in result.stderr, (
        result.stderr[-2000:]
    )
    assert "Traceback" not in result.stderr, result.stderr[-2000:]
    assert took_s < 120, took_s
