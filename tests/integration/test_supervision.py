"""Supervision of real role processes: a killed role and a hung role are detected within 1 s and
restarted by policy; a killed recorder leaves a recoverable file and continues in a new segment."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from runtime.messages import GameEvent, SessionEvent
from runtime.recording import read_messages, read_metadata
from tests.support.roles import wait_for
from tests.support.sessions import running_session, watching_status

pytestmark = pytest.mark.slow


def test_killed_hung_and_recorder_crash_are_survived(tmp_path: Path) -> None:
    settings = (
        "session.time_scale=5",
        "session.adaptive_time_scale=false",  # times below are read at the configured scale
        "roles.fusion.restart=on-failure",
        "roles.fusion.backoff_s=0.1",
        "roles.recorder.restart=on-failure",
        "roles.recorder.backoff_s=0.1",
    )
    with running_session("configs/ci.yaml", tmp_path, *settings) as session:
        session.wait_for_file("00-trial1.mcap")
        clock, scale = session.clock, float(session.info["time_scale"])  # type: ignore[arg-type]
        with watching_status(session, "fusion") as fusion:
            time.sleep(2)
            first = session.wait_pid("fusion")
            killed_at = clock.now_ns()
            os.kill(first, signal.SIGKILL)
            time.sleep(3)
            # a loaded machine may take longer than the pause to restart it: stop the new one once it runs
            second = session.wait_pid("fusion")
            wait_for(
                lambda: any(s.pid == second and s.state in ("ready", "running") for s in fusion), 60, "fusion"
            )
            hung_at = clock.now_ns()
            os.kill(second, signal.SIGSTOP)  # alive for the OS and zenoh, but silent
            time.sleep(3)
        recorder_killed_at = clock.now_ns()
        os.kill(session.wait_pid("recorder"), signal.SIGKILL)
        status, stderr = session.finish()
    assert status == 0, stderr[-3000:]
    session_dir = session.session_json.parent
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
