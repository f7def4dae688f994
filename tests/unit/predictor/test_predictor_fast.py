"""The fast path equals scikit-learn's predict_proba; the online scorer equals the offline rows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from predictor.candidates import BlockCopyRules
from predictor.episodes import load_dataset
from predictor.fast import FastPipeline, svc_decision
from predictor.models import CalibrationSVC, FeatureParams, calibration_split, fit_model, make_model
from predictor.online import OnlineScorer
from predictor.rows import build_rows
from predictor.scoring import EpisodeGrid


@pytest.fixture(scope="module")
def fitted(study: Path):  # type: ignore[no-untyped-def]
    ds = load_dataset([study])
    out = {}
    for action in ("pick", "place"):
        rows = build_rows(ds, action, 300, 30)
        out[action] = (rows, make_model("svm", action, FeatureParams()).fit(rows.X(0), rows.y))
    return ds, out


@pytest.mark.parametrize("action", ["pick", "place"])
def test_fast_path_equals_sklearn(fitted, action: str) -> None:  # type: ignore[no-untyped-def]
    _, models = fitted
    rows, pipe = models[action]
    X = np.vstack([rows.X(s)[:200] for s in (0, 7, 30)])
    expected = pipe.predict_proba(X)[:, 1]
    np.testing.assert_allclose(FastPipeline.from_pipeline(pipe).proba(X), expected, atol=2e-5)
    np.testing.assert_allclose(FastPipeline.from_pipeline(pipe, np.float64).proba(X), expected, atol=1e-9)


def test_online_scorer_is_the_offline_model(fitted) -> None:  # type: ignore[no-untyped-def]
    ds, models = fitted
    rows, pipe = models["place"]
    episode = rows.episodes[3]
    trial = ds.trials[episode.trial]
    end = episode.action_index
    windows = {
        oid: trial.distances_mm[max(end - 299, 0) : end + 1, col] for oid, col in trial.columns.items()
    }
    windows = {k: np.r_[np.full(300 - len(v), np.nan), v] for k, v in windows.items()}
    scorer = OnlineScorer.from_models({"place": {"svm": pipe}}, FeatureParams(), "place")
    probs = scorer.probabilities(episode.context, windows)
    offline = pipe.predict_proba(rows.X(0, rows.rows_of(np.array([3]))))[:, 1]
    np.testing.assert_allclose(list(probs.values()), offline, atol=2e-5)
    # its speed is measured in benchmarks/bench_predictor.py, not here (the machine is shared)
    # the context comes from a game state through the same rules as offline
    assert BlockCopyRules().place_is_low_chance(episode.context) == episode.low_chance


def test_episode_argmax_breaks_ties_without_bias() -> None:
    episode = np.repeat(np.arange(400), 4)
    y = np.tile([0, 0, 0, 1], 400)
    grid = EpisodeGrid.of(episode, y, seed=3)
    assert grid.correct(np.arange(1600.0) % 4).all()
    tied = grid.correct(np.zeros(1600)).mean()
    assert 0.15 < tied < 0.35  # a tie is a random choice, not always the first candidate
    assert grid.correct(np.where(y == 1, -np.inf, 0.0)).mean() < 0.01
    # no candidate has a score (nearest without a valid sample): still a random choice, not the first
    assert 0.15 < grid.correct(np.full(1600, -np.inf)).mean() < 0.35
    assert 0.15 < grid.correct(np.full(1600, np.nan)).mean() < 0.35


def test_an_episode_whose_target_is_no_candidate_is_always_missed() -> None:
    episode = np.repeat(np.arange(3), 2)
    y = np.array([1, 0, 0, 0, 0, 1])
    grid = EpisodeGrid.of(episode, y)
    assert grid.label_pos.tolist() == [0, -1, 1]
    assert grid.correct(np.array([1.0, 0.0, 1.0, 0.0, 0.0, 1.0])).tolist() == [True, False, True]


@pytest.mark.parametrize("action", ["pick", "place"])
def test_calibration_decisions_are_libsvm_s(fitted, action: str) -> None:  # type: ignore[no-untyped-def]
    """The evaluation's SVM fits its sigmoid on matrix-product decision values: they are libsvm's,
    and the fitted model's probabilities are those of the plain SVC's fit."""
    _, models = fitted
    rows, pipe = models[action]
    X = pipe[:-1].transform(np.vstack([rows.X(s)[:300] for s in (0, 30)]))
    svc = pipe[-1].calibrated_classifiers_[0].estimator
    np.testing.assert_allclose(svc_decision(svc, X), svc.decision_function(X), rtol=0, atol=1e-9)
    groups = rows.episode
    ours = fit_model("svm", action, FeatureParams(), rows.X(0), rows.y, groups)
    assert isinstance(ours[-1].calibrated_classifiers_[0].estimator, CalibrationSVC)
    plain = make_model("svm", action, FeatureParams())
    plain.set_params(svm__cv=[calibration_split(rows.y, groups)], svm__ensemble=True)
    plain.fit(rows.X(0), rows.y)
    Xr = rows.X(7)
    np.testing.assert_allclose(ours.predict_proba(Xr), plain.predict_proba(Xr), rtol=0, atol=1e-9)
