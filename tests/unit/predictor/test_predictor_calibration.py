"""Calibrated confidence and anticipation in the report (issue 16): the measures themselves."""

from __future__ import annotations

import numpy as np
import pytest

from predictor.evaluate.outcome import anticipation, calibration
from predictor.scoring import EpisodeGrid


def test_confidence_is_the_normalised_probability_of_the_prediction() -> None:
    episode = np.array([0, 0, 1, 1, 1, 2, 2])
    y = np.array([1, 0, 0, 0, 1, 0, 0])  # episode 2: the target is no candidate
    grid = EpisodeGrid.of(episode, y)
    conf, brier = grid.confidence(np.array([0.6, 0.2, 0.1, 0.1, 0.0, 0.0, 0.0]))
    assert conf[0] == pytest.approx(0.75) and brier[0] == pytest.approx(0.25**2 * 2)
    # episode 1 predicts one of the tied 0.1s: confidence 0.5; the target (0.0) gets nothing
    assert conf[1] == pytest.approx(0.5) and brier[1] == pytest.approx(0.25 + 0.25 + 1.0)
    # all zero: uniform over its two candidates; no target, so Brier is the sum of squares
    assert conf[2] == pytest.approx(0.5) and brier[2] == pytest.approx(0.5)


def test_ece_is_near_zero_for_calibrated_and_large_for_overconfident() -> None:
    rng = np.random.default_rng(0)
    conf = rng.uniform(0.3, 1.0, 20_000)
    right = rng.random(20_000) < conf
    good = calibration(conf, np.zeros_like(conf), right)
    assert good["ece"] < 0.02 and good["n_episodes"] == 20_000
    over = calibration(np.full(20_000, 0.95), np.zeros(20_000), rng.random(20_000) < 0.6)
    assert over["ece"] == pytest.approx(0.35, abs=0.02)
    assert sum(b["n"] for b in over["reliability"]) == 20_000


def test_anticipation_is_the_first_t_prior_below_each_level() -> None:
    t = [0.0, 0.5, 1.0, 1.5]
    assert anticipation([0.9, 0.85, 0.7, 0.5], t) == {"below_80": 1.0, "below_60": 1.5}
    assert anticipation([0.9, None, 0.82, 0.81], t) == {"below_80": None, "below_60": None}
