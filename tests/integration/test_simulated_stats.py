"""A small simulated study measured by `predictor.stats`: the participant model against the paper.

6 people × 1 trial (the paper: 16 × 3), so the bounds are looser than docs/participant-model.md's
targets for the whole study.
"""

from __future__ import annotations

import pytest

from blockcopy.simulate import run_study, study_jobs
from predictor.stats import measure, summarise
from runtime.config import load_config_text

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def stats(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    out = tmp_path_factory.mktemp("study")
    done = []
    run_study(study_jobs(load_config_text("{}", "<test>"), 6, 1, 0, False, out), 2, done.append)
    assert len(done) == 6 and all(d.completed for d in done)
    return summarise(measure([out]))


def test_episode_durations_match_the_paper(stats: dict[str, dict[str, float]]) -> None:
    pick, place = stats["pick_s"], stats["place_s"]
    assert pick["n"] >= 110 and place["n"] >= 110
    assert abs(pick["mean"] - 3.61) < 0.15 * 3.61 and abs(pick["sd"] - 1.36) < 0.3 * 1.36
    assert abs(place["mean"] - 4.65) < 0.15 * 4.65 and abs(place["sd"] - 1.34) < 0.3 * 1.34
    assert place["mean"] > pick["mean"] + 0.5


def test_gaze_figures_are_in_the_issue_ranges(stats: dict[str, dict[str, float]]) -> None:
    assert 200 <= stats["fixation_ms"]["median"] <= 300
    assert 0.4 <= stats["final_look_before_pick_s"]["median"] <= 0.8
    assert 1.0 <= stats["final_look_before_place_s"]["median"] <= 1.55
    assert 0.55 <= stats["first_destination_look_after_pick_s"]["median"] <= 0.85
    assert 0.0 <= stats["mismatch_rate"] < 0.1  # type: ignore[operator]


def test_tracking_losses_are_in_the_issue_ranges(stats: dict[str, float]) -> None:
    assert 0.83 <= stats["valid_gaze_fraction"] <= 0.93
    assert 35 <= stats["short_losses_per_min"] <= 65  # ~40 short losses + 10-15 blinks per minute
    assert 0.5 <= stats["long_losses_per_min"] <= 2.5  # one every 30-60 s (some are < 0.5 s)
