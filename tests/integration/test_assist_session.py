"""The robot acts on the prediction in a real session (obey and rebel), and the recording passes
the checks every session's does: valid schemas, no gaps, Foxglove's own reader."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from collections import Counter
from pathlib import Path

import jsonschema
import pytest
from mcap.reader import make_reader

from runtime.messages import AssistCommand, GameEvent, RobotTip
from runtime.recording import read_messages, read_metadata
from tests.support.sessions import REPO, run_session

pytestmark = pytest.mark.slow

CHECK = REPO / "tools" / "mcap-check"
#: Messages per channel validated in Python (Foxglove's reader validates them all).
PER_CHANNEL = 300
ASSIST_TOPICS = ("/assist/command", "/participant/response")
NODE = shutil.which("node")


@pytest.fixture(scope="module", params=["obey", "rebel"])
def assisted(request: pytest.FixtureRequest, trained_model: Path, tmp_path_factory: pytest.TempPathFactory):
    policy = request.param
    out = tmp_path_factory.mktemp(f"assist-{policy}")
    result = run_session(
        "configs/ci-assist.yaml",
        out,
        f"robot.assist.policy={policy}",
        f"roles.predictor.model={trained_model}",
    )
    assert result.returncode == 0, result.stderr[-3000:]
    (path,) = out.rglob("*.mcap")
    return policy, path


def test_the_robot_acts_and_the_trial_completes(assisted: tuple[str, Path]) -> None:
    policy, path = assisted
    msgs = list(read_messages(path))
    events = [r.message for r in msgs if isinstance(r.message, GameEvent)]
    kinds = Counter(e.kind for e in events)
    assert kinds["trial_complete"] == 1 and kinds["place"] == 19
    commands = [r.message for r in msgs if isinstance(r.message, AssistCommand)]
    acted = [c for c in commands if c.target_id is not None]
    assert len(acted) >= 10 and {c.policy for c in commands} == {policy}
    for c in acted:
        assert c.probability is not None and c.probability >= 0.5
        if policy == "obey":
            assert c.target_id == c.predicted_id
        else:
            assert c.target_id != c.predicted_id
            assert c.target_probability is not None and c.target_probability <= c.probability
    robots = [r.message for r in msgs if isinstance(r.message, RobotTip)]
    assert robots, "no game/robot samples"
    assert max(math.hypot(t.offset_x_mm, t.offset_y_mm) for t in robots) <= 80.0 + 1e-6
    assert any(math.hypot(t.offset_x_mm, t.offset_y_mm) > 1.0 for t in robots), "the tip never moved"
    meta = read_metadata(path)["blockcopy.session"]
    assert meta["condition"] == policy


def test_the_assisted_recording_has_no_gaps_and_valid_schemas(assisted: tuple[str, Path]) -> None:
    _, path = assisted
    # the recorder's own per-channel counters (as the liveness tests read them): no seq missing
    channels = json.loads(read_metadata(path)["blockcopy.summary"]["channels"])
    streams = {key.split("/", 2)[2] for key in channels if key.startswith("bc/")}
    assert {"assist/command", "game/robot", "intent/pick", "intent/place"} <= streams
    for key, s in channels.items():
        assert s["gaps"] == 0 and s["out_of_order"] == 0, (key, s)
    # Python's jsonschema takes minutes for every message of a session on a loaded machine (past
    # the test's timeout beside two busy loops): here the first messages of each channel and every
    # message of the assistance channels; Foxglove's reader (ajv, below) validates every message.
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        validators = {
            sid: jsonschema.Draft202012Validator(json.loads(s.data)) for sid, s in summary.schemas.items()
        }
        whole = [c.topic for c in summary.channels.values() if c.topic.endswith(ASSIST_TOPICS)]
        for schema, _, message in reader.iter_messages(topics=whole):
            validators[schema.id].validate(json.loads(message.data))
        assert summary.statistics is not None
        counts = summary.statistics.channel_message_counts
        wanted = {c.topic: min(PER_CHANNEL, counts.get(i, 0)) for i, c in summary.channels.items()}
        checked: Counter[str] = Counter()
        for schema, channel, message in reader.iter_messages():
            if checked[channel.topic] < wanted[channel.topic]:
                validators[schema.id].validate(json.loads(message.data))
                checked[channel.topic] += 1
                if checked == wanted:
                    break
    assert checked == wanted


@pytest.mark.skipif(
    NODE is None or not (CHECK / "node_modules").is_dir(), reason="node and tools/mcap-check (make test)"
)
def test_foxglove_reader_opens_the_assisted_recording(assisted: tuple[str, Path]) -> None:
    _, path = assisted
    assert NODE is not None
    result = subprocess.run(
        [NODE, str(CHECK / "check.mjs"), str(path)], capture_output=True, text=True, timeout=120, cwd=REPO
    )
    assert result.returncode == 0, result.stderr[-2000:]
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["invalid"] == 0
    assert {"blockcopy.AssistCommand", "blockcopy.RobotTip"} <= set(summary["schemas"])
