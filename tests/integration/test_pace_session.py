"""The pace: a simulated session whose live loop falls behind slows down, keeps every sample in
order, and speeds up again (runtime/pace.py)."""

from __future__ import annotations

import json
import os
import re
import signal
import time
from pathlib import Path

import pytest

from runtime.messages import GameEvent, GameState, SessionEvent
from runtime.recording import read_messages, read_metadata
from tests.support.sessions import running_session

pytestmark = pytest.mark.slow

CHANGE = re.compile(r"time scale ([\d.]+) -> ([\d.]+)")


def test_a_session_whose_tip_falls_behind_slows_down_and_comes_back(tmp_path: Path) -> None:
    trials = "[" + ", ".join(f"{{name: pace{i}, seed: {900 + i}}}" for i in range(3)) + "]"
    # fusion stopped for 3 s: below the hang timeout set here, so it is left to go on
    settings = ("session.time_scale=20", f"session.trials={trials}", "session.hang_timeout_s=4")
    with running_session("configs/ci.yaml", tmp_path, *settings) as session:
        session.wait_for_file("00-pace0.mcap")
        fusion = session.wait_pid("fusion")
        time.sleep(0.5)
        os.kill(fusion, signal.SIGSTOP)  # the tip the game shows stands still: the live loop falls behind
        time.sleep(3.0)
        os.kill(fusion, signal.SIGCONT)
        status, stderr = session.finish(timeout_s=900)
    assert status == 0, stderr[-3000:]
    changes = [(float(a), float(b)) for a, b in CHANGE.findall(stderr)]
    assert changes and changes[0] == (20.0, 14.0), stderr[-3000:]
    assert all(b >= 1.0 for _, b in changes)
    assert any(b > a for a, b in changes), f"never sped up again: {changes}"
    files = sorted(tmp_path.rglob("*.mcap"))
    assert len(files) == 3
    recorded: list[SessionEvent] = []
    for path in files:
        summary = json.loads(read_metadata(path)["blockcopy.summary"]["channels"])
        for key, s in summary.items():  # the clock's changes of rate kept every stream in order
            assert s["gaps"] == 0 and s["out_of_order"] == 0, (path.name, key, s)
        messages = [r.message for r in read_messages(path)]
        states = [m.t_ns for m in messages if isinstance(m, GameState)]
        assert states == sorted(states)
        assert any(isinstance(m, GameEvent) and m.kind == "trial_complete" for m in messages), path.name
        recorded += [m for m in messages if isinstance(m, SessionEvent) and m.kind == "time_scale"]
    # what was recorded says what the launcher did (a change between two trials is in no file)
    assert {m.detail.split(":")[0] for m in recorded} <= {f"{a:g} -> {b:g}" for a, b in changes}
