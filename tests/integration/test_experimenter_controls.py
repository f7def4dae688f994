"""The experimenter's controls in a running session, from a terminal (`blockcopy control`):
pause, resume, annotate and redo a trial, abort the session; what the recordings show of each."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from recorder.recover import is_finished
from runtime.messages import GameEvent, SessionEvent
from runtime.recording import find_recordings, read_messages
from tests.support.sessions import blockcopy, control, running_session, wait_for_trial

pytestmark = pytest.mark.slow


def events_of(path: Path) -> list[SessionEvent | GameEvent]:
    return [
        r.message
        for r in read_messages(path)
        if isinstance(r.message, SessionEvent)
        or (isinstance(r.message, GameEvent) and r.message.kind not in ("rotate", "pick", "mismatch"))
    ]


def test_pause_resume_annotate_and_redo_a_trial(tmp_path: Path) -> None:
    with running_session("configs/ci.yaml", tmp_path) as session:
        wait_for_trial(session)
        assert control(session, "resume").returncode == 1  # not paused: refused, nothing sent
        paused = control(session, "pause", "the participant asks for a break")
        assert paused.returncode == 0 and "trial 0 paused" in paused.stdout, paused.stdout + paused.stderr
        again = control(session, "pause")
        assert again.returncode == 1 and "already paused" in again.stdout
        time.sleep(2.0)  # 20 s of session time at the config's scale: no placement while paused
        resumed = control(session, "resume")
        assert resumed.returncode == 0 and "resumed" in resumed.stdout
        note = control(session, "annotate", "tracker", "wobbled", "at", "the", "left", "edge")
        assert note.returncode == 0 and "recorded" in note.stdout
        assert control(session, "annotate").returncode == 2  # no text: a usage error
        redo = control(session, "redo", "the tracker lost the robot")
        assert redo.returncode == 0 and "starts again" in redo.stdout
        code, stderr = session.finish()
        assert code == 0, stderr[-3000:]
    session_dir = next(tmp_path.rglob("session.json")).parent
    (abandoned,) = (session_dir / "abandoned").glob("*.mcap")
    assert abandoned.name == "00-trial1.attempt1.mcap" and is_finished(abandoned)
    assert find_recordings([tmp_path]) == [session_dir / "00-trial1.mcap"]  # a study skips it

    first = events_of(abandoned)
    # the launcher's events in the order asked, the game's in the order it did them (the two come
    # from two processes: which reaches the recorder first is the machine's business)
    others = ("trial_start", "time_scale")  # the pace's changes come when the machine makes them
    launcher = [e.kind for e in first if isinstance(e, SessionEvent) and e.kind not in others]
    assert launcher[:4] == ["paused", "resumed", "annotation", "trial_redo"], launcher
    game = [e.kind for e in first if isinstance(e, GameEvent) and e.kind in ("paused", "resumed")]
    assert game == ["paused", "resumed"]
    by_kind = {(type(e).__name__, e.kind): e for e in first}
    note_event = by_kind[("SessionEvent", "annotation")]
    assert isinstance(note_event, SessionEvent) and note_event.role == "experimenter"
    assert note_event.detail.endswith("(blockcopy control): tracker wobbled at the left edge")
    assert "asks for a break" in by_kind[("SessionEvent", "paused")].detail  # type: ignore[union-attr]
    pause_ns, resume_ns = by_kind[("GameEvent", "paused")].t_ns, by_kind[("GameEvent", "resumed")].t_ns
    assert resume_ns - pause_ns > 10e9
    assert not any(
        isinstance(e, GameEvent) and e.kind == "place" and pause_ns < e.t_ns < resume_ns for e in first
    )
    assert not any(e.kind == "trial_complete" for e in first)

    redone = events_of(session_dir / "00-trial1.mcap")
    complete = [e for e in redone if isinstance(e, GameEvent) and e.kind == "trial_complete"]
    assert len(complete) == 1 and complete[0].placed == 19
    assert sum(isinstance(e, GameEvent) and e.kind == "trial_start" for e in redone) == 1


def test_abort_ends_the_session_with_its_file_closed(tmp_path: Path) -> None:
    with running_session("configs/ci.yaml", tmp_path) as session:
        wait_for_trial(session)
        aborted = control(session, "abort", "the eye tracker failed")
        assert aborted.returncode == 0 and "the session stops" in aborted.stdout
        code, stderr = session.finish(timeout_s=60)
    assert code == 1 and "aborted by the experimenter" in stderr and "the eye tracker failed" in stderr
    (path,) = tmp_path.rglob("*.mcap")
    assert is_finished(path)
    events = events_of(path)
    assert any(isinstance(e, SessionEvent) and e.kind == "aborted" for e in events)
    assert not any(e.kind == "trial_complete" for e in events)


def test_control_of_a_session_that_is_not_there(tmp_path: Path) -> None:
    result = blockcopy("control", str(tmp_path / "nowhere"), "status", timeout=60)
    assert result.returncode == 2 and "not a session.json" in result.stderr
