"""The batch simulator in this process: layout, metadata, stream semantics, determinism."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import pytest

from blockcopy.simulate import (
    SimulationError,
    TrialDone,
    participant_seed,
    run_study,
    study_jobs,
    trial_seed,
)
from runtime.config import load_config_text
from runtime.messages import GameEvent, HandleEvent, ScreenGaze, TipPosition
from runtime.recording import SUMMARY_METADATA, read_messages, read_metadata


def simulate(out: Path, seed: int = 0, trials: int = 1, practice: bool = False) -> list[TrialDone]:
    done: list[TrialDone] = []
    jobs = study_jobs(load_config_text("{}", "<test>"), 1, trials, seed, practice, out)
    run_study(jobs, 1, done.append)
    return done


@pytest.fixture(scope="module")
def one_trial(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[TrialDone]]:
    out = tmp_path_factory.mktemp("batch")
    return out, simulate(out)


def test_layout_and_metadata(one_trial: tuple[Path, list[TrialDone]]) -> None:
    out, done = one_trial
    (path,) = out.rglob("*.mcap")
    assert path.relative_to(out).parts == ("S01", "S01-batch-seed0", "00-trial1.mcap")
    assert done[0].completed and done[0].path == str(path)
    meta = read_metadata(path)["blockcopy.session"]
    assert (meta["source"], meta["participant"], meta["trial_name"], meta["practice"]) == (
        "batch",
        "S01",
        "trial1",
        "false",
    )
    assert meta["seed"] == str(trial_seed(0, 1, 0))
    config = json.loads(meta["config"])
    assert config["roles"]["participant"]["seed"] == participant_seed(0, 1) == 1
    assert json.loads(read_metadata(path)[SUMMARY_METADATA]["total_gaps"]) == 0


def test_streams_follow_the_live_semantics(one_trial: tuple[Path, list[TrialDone]]) -> None:
    (path,) = one_trial[0].rglob("*.mcap")
    t_ns: dict[str, list[int]] = defaultdict(list)
    seqs: dict[str, list[int]] = defaultdict(list)
    events: list[GameEvent] = []
    handles: dict[int, HandleEvent] = {}
    for rec in read_messages(path):
        stream = rec.key.split("/", 2)[2]
        t_ns[stream].append(rec.message.t_ns)
        seqs[stream].append(rec.message.seq)
        assert rec.log_time_ns == rec.message.t_ns + 1_000_000
        if isinstance(rec.message, GameEvent):
            events.append(rec.message)
        elif isinstance(rec.message, HandleEvent):
            handles[rec.message.seq] = rec.message
        elif isinstance(rec.message, TipPosition | ScreenGaze):
            assert rec.message.source_seq == rec.message.seq  # one fused sample per device sample
    for stream, rate in (
        ("optitrack/pose", 120),
        ("eyetracker/gaze", 75),
        ("game/state", 60),
        ("fusion/tip", 120),
    ):
        span_s = (t_ns[stream][-1] - t_ns[stream][0]) / 1e9
        assert abs(len(t_ns[stream]) / span_s - rate) < 0.1, stream
    for stream, s in seqs.items():
        ordered = sorted(s)
        assert ordered == list(range(ordered[0], ordered[0] + len(ordered))), stream
    assert sum(e.kind == "place" for e in events) == 19 and events[-1].kind == "trial_complete"
    for e in events:
        if e.kind in ("pick", "place") and e.handle_seq is not None:
            assert handles[e.handle_seq].t_ns == e.t_ns


def test_same_seed_same_bytes_other_seed_other_data(
    one_trial: tuple[Path, list[TrialDone]], tmp_path: Path
) -> None:
    (first,) = one_trial[0].rglob("*.mcap")
    simulate(tmp_path / "again")
    (again,) = (tmp_path / "again").rglob("*.mcap")
    assert again.read_bytes() == first.read_bytes()
    simulate(tmp_path / "other", seed=1)
    (other,) = (tmp_path / "other").rglob("*.mcap")
    assert other.read_bytes() != first.read_bytes()


def test_a_config_that_cannot_be_simulated_is_refused(tmp_path: Path) -> None:
    config = load_config_text("{}", "bad.yaml", ["roles.optitrack.backend=natnet"])
    with pytest.raises(SimulationError, match="natnet"):
        study_jobs(config, 1, 1, 0, False, tmp_path)
    config = load_config_text("roles:\n  game:\n", "few.yaml")
    with pytest.raises(SimulationError, match="needed"):
        study_jobs(config, 1, 1, 0, False, tmp_path)
