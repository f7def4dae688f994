"""The joint model trained on windows before the action too (``joint_priors_s``): which windows it
gets, that the evaluation and ``train`` use them, and that a t_prior outside the sweep is refused."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from predictor.cli import evaluate_main, train_main
from predictor.episodes import load_dataset
from predictor.errors import EvaluationError
from predictor.evaluate import EvalConfig, fit_models
from predictor.models import BASELINES, FeatureParams
from predictor.rows import build_rows


def test_each_shift_is_its_own_episode_and_unscored_windows_are_left_out(study: Path) -> None:
    ds = load_dataset([study])
    since_pick = [e.action_index - e.start_index for e in ds.of("place")]
    back = int(np.median(since_pick))  # half the place windows this far back end before their pick
    rows = build_rows(ds, "place", 300, back)
    every = np.arange(len(rows.y))
    X, y, g = rows.at_shifts(every, (0, back))
    later = every[rows.scored(back + 1)[back][rows.episode]]
    assert 0 < len(later) < len(every)
    assert len(X) == len(every) + len(later)
    np.testing.assert_array_equal(X[len(every) :], rows.X(back, later))
    np.testing.assert_array_equal(y, np.r_[rows.y, rows.y[later]])
    np.testing.assert_array_equal(g, np.r_[rows.episode, rows.episode[later] + len(rows.episodes)])
    X0, y0, g0 = rows.at_shifts(every, (0,))  # the default: what every model is fitted on
    np.testing.assert_array_equal(X0, rows.X(0))
    np.testing.assert_array_equal(y0, rows.y)
    np.testing.assert_array_equal(g0, rows.episode)


def test_the_joint_model_is_fitted_on_the_earlier_windows_too(study: Path) -> None:
    ds = load_dataset([study])
    config = EvalConfig(FeatureParams(), max_prior_s=1.0, models=("joint", "dwell"), n_jobs=1)
    rows = build_rows(ds, "pick", 300, config.max_shift)
    train = np.arange(len(rows.y))
    at_action = fit_models(rows, train, config, "pick")["joint"][-1]
    wider = EvalConfig(
        FeatureParams(), max_prior_s=1.0, models=("joint", "dwell"), n_jobs=1, joint_priors_s=(0, 1)
    )
    over = fit_models(rows, train, wider, "pick")["joint"][-1]
    assert not np.allclose(over.coef_, at_action.coef_)
    assert wider.joint_shifts == (0, 75)
    with pytest.raises(EvaluationError, match=r"joint_priors_s \[0, 2\]"):
        EvalConfig(max_prior_s=1.0, joint_priors_s=(0, 2))


def test_the_report_and_the_model_record_the_priors(study: Path, tmp_path: Path) -> None:
    assert (
        evaluate_main(
            [study], tmp_path / "e", "kfold5", max_prior_s=0.2, compare_gaps=False, joint_priors_s=(0, 0.2)
        )
        == 0
    )
    report = json.loads((tmp_path / "e" / "report.json").read_text())
    assert report["training"] == {"joint_priors_s": [0, 0.2]}
    assert evaluate_main([study], tmp_path / "x", "kfold5", max_prior_s=0.2, joint_priors_s=(0.5,)) == 2
    assert train_main([study], tmp_path / "m", models=("joint",), joint_priors_s=(0, 0.5)) == 0
    manifest = json.loads(next((tmp_path / "m").glob("*.json")).read_text())
    assert manifest["training"]["joint_priors_s"] == [0, 0.5]
    assert evaluate_main([study], tmp_path / "s", model=tmp_path / "m", max_prior_s=0.1) == 0
    scored = json.loads((tmp_path / "s" / "report.json").read_text())["protocols"]["model"]["place"]
    # next_step is left out: the block-copy game has no order of steps
    gaze_baselines = {b for b in BASELINES if b != "next_step"}
    assert set(scored["accuracy"]) == {"joint", *gaze_baselines}, "only the models the directory holds"
    assert scored["accuracy"]["joint"][0] > 0
