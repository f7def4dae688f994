"""The live view (the `viewer` role) seen by Foxglove's own WebSocket client, @foxglove/ws-protocol
(`tools/mcap-check/live-check.mjs`): the channels, their rates, the experimenter's services, and a
session that records as it does without a viewer."""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import pytest

from runtime.launcher import free_port
from runtime.messages import SessionEvent
from runtime.recording import read_messages
from tests.support.sessions import REPO, running_session, wait_for_trial, watching_status

CHECK_DIR = REPO / "tools" / "mcap-check"
NODE = shutil.which("node")
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(NODE is None, reason="node is not on PATH: cannot run Foxglove's WebSocket client"),
    pytest.mark.skipif(
        not (CHECK_DIR / "node_modules" / "@foxglove" / "ws-protocol").is_dir(),
        reason="tools/mcap-check/node_modules is missing: run `npm ci` in tools/mcap-check (make test does)",
    ),
]
TIME_SCALE = 2.0
#: What a viewer should see, in messages per second of session time.
EXPECTED_HZ = {
    "/scene/update": 10.0,
    "/scene/transforms": 10.0,
    "/scene/intent": 10.0,
    "fusion/gaze": 75.0,  # the raw streams: taken in while a client subscribes to them
    "fusion/tip": 120.0,
}


def wait_for_port(port: int, proc: subprocess.Popen[str], timeout_s: float = 90) -> None:
    deadline = time.monotonic() + timeout_s
    while True:
        assert proc.poll() is None, proc.stderr.read()[-3000:] if proc.stderr else "the session ended"
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        assert time.monotonic() < deadline, f"nothing listens on {port} after {timeout_s} s"
        time.sleep(0.2)


def live_check(port: int, seconds: float, *args: str) -> dict[str, Any]:
    assert NODE is not None
    done = subprocess.run(
        [NODE, str(CHECK_DIR / "live-check.mjs"), f"ws://127.0.0.1:{port}", str(seconds), *args],
        capture_output=True,
        text=True,
        timeout=seconds + 90,
        cwd=REPO,
    )
    assert done.returncode == 0, done.stderr
    return dict(json.loads(done.stdout))


def test_foxglove_client_sees_the_scene_gaze_and_intent_and_calls_the_controls(
    trained_model: Path, tmp_path: Path
) -> None:
    port = free_port()
    settings = (
        f"roles.predictor.model={trained_model}",
        f"roles.viewer.port={port}",
        f"session.time_scale={TIME_SCALE}",
        "session.duration_s=60",
    )
    with running_session("configs/ci-predictor.yaml", tmp_path, *settings) as session:
        wait_for_port(port, session.proc)
        wait_for_trial(session)  # redo and pause ask for a running trial
        with watching_status(session, "viewer") as statuses:
            seen = live_check(
                port,
                6.0,
                *("--subscribe", "/scene/", "--subscribe", "fusion/", "--subscribe", "/intent/"),
                *("--call", "/blockcopy/annotate=seen from Foxglove", "--call", "/blockcopy/redo"),
            )
            # the client has gone: the streams only it wanted (fusion/tip, fusion/clock) are let go
            deadline = time.monotonic() + 30
            while not (statuses and statuses[-1].counters.get("unsubscriptions", 0) >= 1):
                assert time.monotonic() < deadline, statuses[-1:] or "no heartbeat of the viewer"
                time.sleep(0.2)
        code, stderr = session.finish()
    assert code == 0, stderr[-3000:]
    assert f"live view: ws://127.0.0.1:{port}" in stderr
    session_id = str(session.info["session_id"])
    assert seen["server"]["sessionId"] == session_id
    assert {"services", "time"} <= set(seen["server"]["capabilities"])
    assert seen["services"] == [
        f"/blockcopy/{c}" for c in sorted(["pause", "resume", "redo", "abort", "annotate", "status"])
    ]

    channels = seen["channels"]
    by_stream = {topic.removeprefix(f"bc/{session_id}/"): ch for topic, ch in channels.items()}
    assert by_stream["/scene/update"]["schema"] == "foxglove.SceneUpdate"
    assert by_stream["/scene/transforms"]["schema"] == "foxglove.FrameTransforms"
    assert by_stream["fusion/gaze"]["schema"] == "blockcopy.ScreenGaze"
    assert all(ch["invalid"] == 0 for ch in channels.values())
    for stream, hz in EXPECTED_HZ.items():
        ch = by_stream[stream]
        rate = (ch["messages"] - 1) / ((ch["last_ns"] - ch["first_ns"]) / 1e9)  # per session second
        assert 0.6 * hz <= rate <= 1.4 * hz, (stream, rate)

    assert seen["calls"]["/blockcopy/annotate"]["accepted"] is True
    # the trial runs (60 s of session time, 30 s of real time, from before the client connected)
    assert seen["calls"]["/blockcopy/redo"]["accepted"] is True, seen["calls"]

    session_dir = next(tmp_path.rglob("session.json")).parent
    events: list[SessionEvent] = []
    files = [*sorted((session_dir / "abandoned").glob("*.mcap")), session_dir / "00-trial1.mcap"]
    assert len(files) == 2
    for path in files:
        streams: dict[str, list[int]] = defaultdict(list)
        for rec in read_messages(path):
            if isinstance(rec.message, SessionEvent):
                events.append(rec.message)
            streams[rec.key.split("/", 2)[2]].append(rec.sequence)
        # the viewer publishes nothing into the session but its clock measurements, and loses nothing
        assert [s for s in streams if s.startswith("viewer/")] in ([], ["viewer/clock"])
        for stream, seqs in streams.items():
            ordered = sorted(seqs)
            assert ordered == list(range(ordered[0], ordered[0] + len(ordered))), f"gap in {stream} of {path}"
    # Everything the recorder took in or made while the client watched reached the client too
    # (the predictor's rate is what it manages on this machine: the newest of a backlog; the
    # scene's messages are the recording's, with their log times).
    first = files[0]  # the client watched the first attempt (it asked for the redo at half-time)
    for topic, ch in channels.items():
        if not topic.startswith("bc/") and topic not in EXPECTED_HZ:
            continue  # /scene/events: none may fall in the client's seconds
        taken = sum(
            1
            for path in files
            for r in read_messages(path, keys=[topic])
            if ch["first_ns"] <= r.log_time_ns <= ch["last_ns"]
        )
        assert ch["messages"] >= 0.95 * taken, (topic, ch["messages"], taken, first)
    notes = [e for e in events if e.kind == "annotation"]
    assert len(notes) == 1 and notes[0].detail.endswith("(live view): seen from Foxglove")
    assert "Foxglove client" in notes[0].detail
    assert [e.kind for e in events if e.kind == "trial_redo"] == ["trial_redo"]
