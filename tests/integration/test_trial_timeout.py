"""The launcher's trial timeout bounds standing still, not taking long: a loaded machine makes a
trial longer (in session time too), and that trial must finish; a trial that stops placing must not."""

from __future__ import annotations

from pathlib import Path

import pytest

from runtime.messages import GameEvent
from runtime.recording import read_messages
from tests.support.sessions import run_session

pytestmark = pytest.mark.slow

#: Session seconds: well under a whole trial (about 130 s), over any one placement. At 2x real time
#: (not CI's 10x) a machine beside two busy loops keeps up, so a placement takes its usual time.
TIMEOUT_S = 60.0


def test_a_trial_longer_than_the_timeout_completes_while_it_keeps_placing(tmp_path: Path) -> None:
    result = run_session(
        "configs/ci.yaml", tmp_path, "session.time_scale=2", f"session.trial_timeout_s={TIMEOUT_S}"
    )
    assert result.returncode == 0, result.stderr[-3000:]
    (path,) = tmp_path.rglob("*.mcap")
    events = [r.message for r in read_messages(path) if isinstance(r.message, GameEvent)]
    start = next(e.t_ns for e in events if e.kind == "trial_start")
    end = next(e.t_ns for e in events if e.kind == "trial_complete")
    assert (end - start) / 1e9 > TIMEOUT_S, "the trial was shorter than the timeout: the test says nothing"


def test_a_trial_that_stops_placing_fails_naming_the_placements(tmp_path: Path) -> None:
    """Without a handle no trigger is ever pulled: nothing is placed, and the launcher says so."""
    result = run_session("configs/ci.yaml", tmp_path, "session.trial_timeout_s=20", "roles.handle=null")
    assert result.returncode != 0
    assert "without progress waiting for trial trial1 to complete" in result.stderr, result.stderr[-2000:]
    assert "placed 0/19; no progress from placements" in result.stderr, result.stderr[-2000:]
    stalled = result.stderr.split("no progress from")[-1]
    assert "launcher" not in stalled.splitlines()[0]
    # the report says what the participant was doing: planning picks that the game never saw
    assert "\n  participant (" in stalled and "picks_planned" in stalled, stalled
