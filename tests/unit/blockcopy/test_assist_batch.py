"""The assistance study in the batch simulator: off is today's session, a rebelling robot is acted
on and resisted, and the comparison's paired statistics."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import pytest

from blockcopy.assistance import TrialMeasures, compare, markdown, measure_trial
from blockcopy.simulate import TrialDone, run_study, study_jobs
from blockcopy.simulate.plan import with_assistance
from runtime.config import PredictorRole, SessionConfig, load_config_text
from runtime.messages import AssistCommand, RobotTip, encode
from runtime.recording import read_messages


def simulate(config: SessionConfig, out: Path, seed: int = 3) -> list[Path]:
    done: list[TrialDone] = []
    run_study(study_jobs(config, 1, 1, seed, False, out), 1, done.append)
    assert all(d.completed for d in done)
    return sorted(out.rglob("*.mcap"))


def data(path: Path) -> list[tuple[str, int, bytes]]:
    return [(r.key, r.log_time_ns, encode(r.message)) for r in read_messages(path)]


def test_a_robot_that_never_acts_leaves_the_recording_as_it_was(tmp_path: Path) -> None:
    (plain,) = simulate(load_config_text("{}", "<plain>"), tmp_path / "plain")
    (off,) = simulate(load_config_text("robot:\n  assist: {policy: off}\n", "<off>"), tmp_path / "off")
    assert data(plain) == data(off)  # every message, byte for byte (the config record differs)


@pytest.mark.slow
def test_a_rebelling_robot_acts_and_is_resisted(trained_model: Path, tmp_path: Path) -> None:
    base = load_config_text("{}", "<rebel>")
    config = with_assistance(base, "rebel")
    config = replace(config, roles=replace(config.roles, predictor=PredictorRole(model=str(trained_model))))
    (path,) = simulate(config, tmp_path)
    msgs = [r.message for r in read_messages(path)]
    acted = [m for m in msgs if isinstance(m, AssistCommand) and m.target_id is not None]
    assert acted and all(c.target_id != c.predicted_id and c.policy == "rebel" for c in acted)
    robots = [m for m in msgs if isinstance(m, RobotTip)]
    assert max(math.hypot(r.offset_x_mm, r.offset_y_mm) for r in robots) <= 80.0 + 1e-6
    measures = measure_trial(path)
    assert measures.completed and measures.commands == len(acted)
    assert measures.corrections >= 1  # the participant resisted at least one pull
    assert measures.on_intent < 0.5  # a rebel goes mostly for what the person does not want


def measures(person: str, completion_s: float, corrections: int = 0) -> TrialMeasures:
    return TrialMeasures(person, "trial1", True, completion_s, 2.0, 3.0, 10, 0, corrections, 5, 0.5)


def test_the_comparison_pairs_each_participant_with_themselves() -> None:
    people = [f"S{k:02d}" for k in range(1, 9)]
    studies = {
        "off": [measures(p, 60.0 + k) for k, p in enumerate(people)],
        # every participant 3 s slower: consistent within people, though small against the spread
        "rebel": [measures(p, 63.0 + k, corrections=2) for k, p in enumerate(people)],
        "obey": [measures(p, 60.0 + k) for k, p in enumerate(people)],
    }
    result = compare(studies)
    rebel = result["measures"]["completion_s"]["rebel"]
    assert rebel["diff"] == pytest.approx(3.0) and rebel["p"] < 0.01
    assert math.isnan(result["measures"]["completion_s"]["obey"]["p"])  # nothing differs
    table = markdown(result, ["off", "obey", "rebel"])
    assert "| trial completion (s) | 63.50 | 63.50 (+0.00, p –) | 66.50 (+3.00, p 0.008) |" in table


def test_an_experimenters_pause_is_no_part_of_the_trials_times(tmp_path: Path) -> None:
    from runtime.keys import SessionKeys
    from runtime.messages import GameEvent
    from runtime.recording import RecordingWriter, SessionMetadata

    keys = SessionKeys("S1")
    meta = SessionMetadata(participant="P01", session="S1", study="b", trial=0, trial_name="t1", seed=1)
    s = 1_000_000_000
    timeline = [
        (0, "trial_start", None),
        (4 * s, "pick", "stock/0"),
        (5 * s, "paused", None),
        (65 * s, "resumed", None),  # a minute's break while holding the piece
        (67 * s, "place", "cell/3"),
        (70 * s, "trial_complete", None),
    ]
    path = tmp_path / "00-t1.mcap"
    with RecordingWriter(path, meta) as writer:
        for seq, (t, kind, obj) in enumerate(timeline):
            ev = GameEvent(t_ns=t, seq=seq, trial=0, kind=kind, object_id=obj)  # type: ignore[arg-type]
            writer.write(keys.data("game", "events"), ev, t)
    m = measure_trial(path)
    assert m.completion_s == 10.0  # 70 s less the 60 s pause
    assert m.pick_s == 4.0 and m.place_s == 3.0  # the place took 1 s before the pause and 2 s after
