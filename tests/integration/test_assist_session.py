"""The robot acts on the prediction in a real session (obey and rebel), and the recording passes
the checks every session's does: valid schemas, no gaps, Foxglove's own reader."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from collections import Counter, defaultdict
from pathlib import Path

import jsonschema
import pytest
from mcap.reader import make_reader

from runtime.messages import AssistCommand, GameEvent, RobotTip
from runtime.recording import read_messages, read_metadata
from tests.support.sessions import REPO, run_session

pytestmark = pytest.mark.slow

CHECK = REPO / "tools" / "mcap-check"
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
    seqs: dict[str, list[int]] = defaultdict(list)
    for rec in read_messages(path):
        seqs[rec.key.split("/", 2)[2]].append(rec.sequence)
    assert {"assist/command", "game/robot", "intent/pick", "intent/place"} <= set(seqs)
    for stream, s in seqs.items():
        ordered = sorted(s)
        assert ordered == list(range(ordered[0], ordered[0] + len(ordered))), f"gap in {stream}"
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        validators = {
            sid: jsonschema.Draft202012Validator(json.loads(s.data)) for sid, s in summary.schemas.items()
        }
        for schema, _, message in reader.iter_messages():
            validators[schema.id].validate(json.loads(message.data))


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
