"""The whole system as a user runs it: `blockcopy run configs/ci.yaml` as a real subprocess."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import time
from collections import Counter, defaultdict
from pathlib import Path

import jsonschema
import pytest
from mcap.reader import make_reader

from runtime.messages import GameEvent, HandleEvent
from runtime.recording import read_messages, read_metadata
from tests.support.sessions import REPO, run_session, running_session

pytestmark = pytest.mark.slow

EXPECTED_RATES_HZ = {
    "optitrack/pose": 120.0,
    "eyetracker/gaze": 75.0,
    "fusion/tip": 120.0,
    "fusion/gaze": 75.0,
    "game/state": 60.0,
}
EVENT_CHANNELS = {"handle/events", "game/events", "participant/gaze", "participant/tip", "participant/handle"}


@pytest.fixture(scope="module")
def ci_session(
    tmp_path_factory: pytest.TempPathFactory,
) -> tuple[subprocess.CompletedProcess[str], float, Path]:
    out = tmp_path_factory.mktemp("ci")
    t0 = time.monotonic()
    result = run_session("configs/ci.yaml", out)
    return result, time.monotonic() - t0, out


def test_ci_session_completes_in_time(
    ci_session: tuple[subprocess.CompletedProcess[str], float, Path],
) -> None:
    result, elapsed, out = ci_session
    assert result.returncode == 0, result.stderr[-3000:]
    assert elapsed < 60, f"took {elapsed:.1f} s"
    assert "recordings in" in result.stdout
    assert len(list(out.rglob("*.mcap"))) == 1


def _recording(out: Path) -> Path:
    (path,) = out.rglob("*.mcap")
    return path


def test_recording_channels_rates_and_gaps(
    ci_session: tuple[subprocess.CompletedProcess[str], float, Path],
) -> None:
    path = _recording(ci_session[2])
    by_stream: dict[str, list[int]] = defaultdict(list)
    seqs: dict[str, list[int]] = defaultdict(list)
    for rec in read_messages(path):
        stream = rec.key.split("/", 2)[2]
        by_stream[stream].append(rec.message.t_ns)
        seqs[stream].append(rec.sequence)
    assert set(EXPECTED_RATES_HZ) | EVENT_CHANNELS <= set(by_stream)
    events = [r.message for r in read_messages(path) if isinstance(r.message, GameEvent)]
    start = next(e.t_ns for e in events if e.kind == "trial_start")
    end = next(e.t_ns for e in events if e.kind == "trial_complete")
    duration_s = (end - start) / 1e9
    assert duration_s > 30
    for stream, rate in EXPECTED_RATES_HZ.items():
        inside = [t for t in by_stream[stream] if start <= t <= end]
        expected = rate * duration_s
        assert abs(len(inside) - expected) <= 0.05 * expected, (stream, len(inside), expected)
    for stream, s in seqs.items():
        ordered = sorted(s)
        assert ordered == list(range(ordered[0], ordered[0] + len(ordered))), f"gap in {stream}"
    summary = read_metadata(path)["blockcopy.summary"]
    assert summary["total_gaps"] == "0"


def test_trial_complete_and_events_agree_with_handle(
    ci_session: tuple[subprocess.CompletedProcess[str], float, Path],
) -> None:
    path = _recording(ci_session[2])
    msgs = list(read_messages(path))
    events = [r.message for r in msgs if isinstance(r.message, GameEvent)]
    handle = {r.message.seq: r.message for r in msgs if isinstance(r.message, HandleEvent)}
    kinds = Counter(e.kind for e in events)
    complete = [e for e in events if e.kind == "trial_complete"]
    assert len(complete) == 1 and complete[0].complete_cells == 24
    assert kinds["place"] == 19
    assert kinds["pick"] == kinds["place"] + kinds["mismatch"]
    for e in events:
        if e.kind in ("pick", "place", "mismatch"):
            h = handle[e.handle_seq]  # type: ignore[index]
            assert h.kind == ("trigger_down" if e.kind == "pick" else "trigger_up")
            assert e.t_ns >= h.t_ns
    rotates = sum(1 for h in handle.values() if h.kind == "rotate")
    assert kinds["rotate"] <= rotates


def test_recording_is_valid_mcap_with_valid_schemas(
    ci_session: tuple[subprocess.CompletedProcess[str], float, Path],
) -> None:
    path = _recording(ci_session[2])
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        validators = {}
        for sid, schema in summary.schemas.items():
            assert schema.encoding == "jsonschema"
            doc = json.loads(schema.data)
            jsonschema.Draft202012Validator.check_schema(doc)
            validators[sid] = jsonschema.Draft202012Validator(doc)
        n = 0
        for schema, channel, message in reader.iter_messages():
            assert channel.message_encoding == "json"
            validators[schema.id].validate(json.loads(message.data))
            n += 1
        assert n == summary.statistics.message_count
        meta = read_metadata(path)["blockcopy.session"]
        assert meta["participant"] == "CI01" and meta["source"] == "live"
        attachments = list(reader.iter_attachments())
        assert [a.name for a in attachments] == ["config.yaml"]


def test_interrupt_stops_every_process_and_leaves_a_valid_recording(tmp_path: Path) -> None:
    with running_session("configs/ci.yaml", tmp_path, "session.time_scale=2") as session:
        session.wait_for_file()
        time.sleep(3)
        session_json = session.session_json
        session.proc.send_signal(signal.SIGINT)
        t0 = time.monotonic()
        status, stderr = session.finish(timeout_s=10)
        assert time.monotonic() - t0 < 5
    assert status != 0
    assert "interrupted" in stderr
    leftovers = subprocess.run(["pgrep", "-f", str(session_json)], capture_output=True, text=True)
    assert leftovers.stdout.strip() == ""
    (path,) = tmp_path.rglob("*.mcap")
    msgs = list(read_messages(path))
    assert len(msgs) > 100
    assert "blockcopy.summary" in read_metadata(path)


def test_recording_opens_in_foxglove_reader(
    ci_session: tuple[subprocess.CompletedProcess[str], float, Path],
) -> None:
    tool = REPO / "tools" / "mcap-check"
    if shutil.which("node") is None or not (tool / "node_modules").is_dir():
        pytest.skip("node or tools/mcap-check/node_modules missing (make test installs it)")
    path = _recording(ci_session[2])
    result = subprocess.run(["node", str(tool / "check.mjs"), str(path)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["invalid"] == 0
    assert summary["messages"] == summary["statistics_message_count"] > 1000
    # the scene channels are there, every message valid against @foxglove/schemas' own schemas
    assert {"blockcopy.scene.Intent", "blockcopy.scene.Event"} <= set(summary["schemas"])
    official = summary["foxglove"]
    assert set(official) == {"foxglove.SceneUpdate", "foxglove.FrameTransforms"}
    assert official["foxglove.SceneUpdate"] == official["foxglove.FrameTransforms"] > 1000  # 10 Hz


def test_ci_natnet_session_completes_a_full_trial(tmp_path: Path) -> None:
    """Motion capture through real NatNet UDP: simulated → our NatNet server → our client → zenoh."""
    result = run_session("configs/ci-natnet.yaml", tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    (path,) = tmp_path.rglob("*.mcap")
    events = [r.message for r in read_messages(path) if isinstance(r.message, GameEvent)]
    assert any(e.kind == "trial_complete" and e.complete_cells == 24 for e in events)
