"""Soak: ten session-minutes of the whole system at time_scale 10, with zero sequence gaps."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from runtime.messages import GameEvent
from runtime.recording import read_messages, read_metadata

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow
TRIALS = "[" + ", ".join(f"{{name: soak{i}, seed: {100 + i}}}" for i in range(5)) + "]"


def test_ten_session_minutes_without_a_gap(tmp_path: Path) -> None:
    env = dict(os.environ, SDL_VIDEODRIVER="dummy")
    result = subprocess.run(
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
            "session.time_scale=10",
            "--set",
            f"session.trials={TRIALS}",
        ],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=400,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    files = sorted(tmp_path.rglob("*.mcap"))
    assert len(files) == 5
    session_ns = 0
    for path in files:
        summary = json.loads(read_metadata(path)["blockcopy.summary"]["channels"])
        assert len(summary) >= 10
        for key, s in summary.items():
            assert s["gaps"] == 0 and s["out_of_order"] == 0, (path.name, key, s)
        events = [r.message for r in read_messages(path) if isinstance(r.message, GameEvent)]
        start = next(e.t_ns for e in events if e.kind == "trial_start")
        end = next(e.t_ns for e in events if e.kind == "trial_complete")
        session_ns += end - start
    assert session_ns >= 600e9, f"only {session_ns / 60e9:.1f} session-minutes"
