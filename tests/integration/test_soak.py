"""Soak: ten session-minutes of the whole system at time_scale 10, with zero sequence gaps."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from runtime.messages import GameEvent
from runtime.recording import read_messages, read_metadata
from tests.support.sessions import run_session

pytestmark = pytest.mark.slow
TRIALS = "[" + ", ".join(f"{{name: soak{i}, seed: {100 + i}}}" for i in range(5)) + "]"


def test_ten_session_minutes_without_a_gap(tmp_path: Path) -> None:
    result = run_session(
        "configs/ci.yaml", tmp_path, "session.time_scale=10", f"session.trials={TRIALS}", timeout=400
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
