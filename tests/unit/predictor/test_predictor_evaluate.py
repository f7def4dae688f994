"""The evaluation end to end on synthetic recordings: protocols, subsets, the report's shape."""

from __future__ import annotations

import json
import logging
import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from blockcopy.cli import main as cli_main
from predictor.cli import evaluate_main, train_main
from predictor.episodes import load_dataset
from predictor.errors import EvaluationError
from predictor.evaluate import EvalConfig, evaluate, evaluate_saved
from predictor.models import FeatureParams
from predictor.persist import load_models
from predictor.protocols import splits
from predictor.workers import worker_count

MODELS = {
    "svm",
    "nearest",
    "dwell",
    "nearest_valid",
    "dwell_valid",
    "boost",
    "joint",
}  # no next_step: no order


def _check_block(block: dict, n_shifts: int) -> None:  # type: ignore[type-arg]
    assert len(block["t_prior_s"]) == n_shifts
    assert block["t_prior_s"][1] == pytest.approx(1 / 75, abs=1e-6)
    assert set(block["accuracy"]) == MODELS
    assert all(len(v) == n_shifts and all(0 <= a <= 1 for a in v) for v in block["accuracy"].values())
    assert 0 < block["chance"] <= 1 and isinstance(block["n_episodes"], int) and block["n_episodes"] > 0
    assert 0 <= block["per_object_accuracy"] <= 1
    assert set(block["low_chance"]) >= {"n_episodes", "chance", "accuracy"}


def test_report_shape_and_plots(study: Path, tmp_path: Path) -> None:
    assert evaluate_main([study], tmp_path, "both", None, max_prior_s=0.2, compare_gaps=True) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    assert set(report["protocols"]) == {"kfold5", "participant"}
    for by_action in report["protocols"].values():
        assert set(by_action) == {"pick", "place"}
        for block in by_action.values():
            _check_block(block, 16)
    # gaze clustered on the target before the action: the learned model beats chance clearly
    place = report["protocols"]["kfold5"]["place"]
    assert place["accuracy"]["svm"][0] > place["chance"] + 0.3
    assert set(report["gap_fill_comparison"]) == {"zero", "hold", "interpolate"}
    assert {p.name for p in tmp_path.glob("*.png")} == {
        "accuracy_kfold5.png",
        "accuracy_participant.png",
        "reliability_kfold5.png",
        "reliability_participant.png",
        "profiles.png",
    }
    for by_action in report["protocols"].values():
        for block in by_action.values():
            assert set(block["calibration"]) == {"svm", "boost", "joint"}
            for cal in block["calibration"].values():
                assert 0 <= cal["brier"] <= 2 and 0 <= cal["ece"] <= 1
                assert sum(b["n"] for b in cal["reliability"]) == cal["n_episodes"] == block["n_episodes"]
            assert set(block["anticipation_s"]) == MODELS


def test_saved_model_protocol(study: Path, tmp_path: Path) -> None:
    assert train_main([study], tmp_path / "model") == 0
    assert evaluate_main([study], tmp_path / "out", "both", tmp_path / "model", max_prior_s=0.1) == 0
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert list(report["protocols"]) == ["model"]
    for block in report["protocols"]["model"].values():
        _check_block(block, 9)  # round(0.1 s * 75 Hz) + 1


def test_participant_protocol_never_shares_a_participant(study: Path) -> None:
    ds = load_dataset([study])
    parts = [ds.participant(e) for e in ds.of("place")]
    folds = list(splits("participant", parts))
    assert len(folds) == 3
    for train, test in folds:
        assert not {parts[i] for i in train} & {parts[i] for i in test}
    covered = np.sort(np.concatenate([t for _, t in folds]))
    np.testing.assert_array_equal(covered, np.arange(len(parts)))
    with pytest.raises(EvaluationError, match="unknown protocol"):
        list(splits("loo", parts))


def test_low_chance_subsets(study: Path) -> None:
    ds = load_dataset([study])
    for e in ds.of("pick"):
        assert e.low_chance == (len(e.candidates) == 4 and all(e.context.partners))  # type: ignore[union-attr]
    for e in ds.of("place"):
        assert e.low_chance == (4 <= e.n_valid <= 6)
    assert any(e.low_chance for e in ds.of("place")) and any(e.low_chance for e in ds.of("pick"))


def test_bad_input_is_an_exit_status(tmp_path: Path) -> None:
    assert evaluate_main([tmp_path / "missing"], tmp_path / "out", "both", None) == 2
    assert evaluate_main([tmp_path], tmp_path / "out", "leave-one-out", None) == 2


def test_gap_comparison_read_off_the_sweep_equals_its_own_run(study: Path) -> None:
    """With kfold5 in the protocols the configured fill's comparison comes from its sweep at shift 0;
    without, it is a cross-validation of its own: both must give the same numbers."""
    ds = load_dataset([study])
    config = EvalConfig(FeatureParams(gap_fill="hold"), max_prior_s=0.1)
    read_off = evaluate(ds, ("kfold5",), config, ("hold", "zero")).gap_fill_comparison
    own = evaluate(ds, ("participant",), config, ("zero", "hold")).gap_fill_comparison
    assert read_off is not None and own is not None
    assert list(read_off) == ["hold", "zero"] and list(own) == ["zero", "hold"]
    assert read_off == own
    assert set(read_off["hold"]["place"]) == {"svm", "dwell"}


def test_feature_options_from_the_command_line(study: Path, tmp_path: Path) -> None:
    args = ["evaluate", str(study), "--out", str(tmp_path), "--protocol", "kfold5", "--max-prior-s", "0.1"]
    args += ["--window-s", "2", "--sigma-mm", "45", "--gap-fill", "zero", "--no-gap-comparison"]
    assert cli_main(args) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["features"] == {"sigma_mm": 45.0, "window_s": 2.0, "rate_hz": 75.0, "gap_fill": "zero"}
    assert "gap_fill_comparison" not in report and list(report["protocols"]) == ["kfold5"]


def test_jobs_change_the_speed_not_the_numbers(study: Path, tmp_path: Path) -> None:
    """One process for loading and folds, or the default (one per core): the same report."""
    base = ["evaluate", str(study), "--protocol", "both", "--max-prior-s", "0.1", "--no-gap-comparison"]
    assert cli_main([*base, "--out", str(tmp_path / "one"), "--jobs", "1"]) == 0
    assert cli_main([*base, "--out", str(tmp_path / "all")]) == 0
    one, every = (json.loads((tmp_path / d / "report.json").read_text()) for d in ("one", "all"))
    for by_action in (one["protocols"], every["protocols"]):
        for block in by_action.values():
            for b in block.values():
                b.pop("timing_s")
    assert one["protocols"] == every["protocols"] and one["dataset"] == every["dataset"]
    assert cli_main([*base, "--out", str(tmp_path / "none"), "--jobs", "0"]) == 2


def without_timing(protocols: dict) -> dict:  # type: ignore[type-arg]
    """The report without its timings and its calibration (probabilities, compared to float32
    precision by :func:`calibration_of`)."""
    drop = ("timing_s", "calibration")
    return {
        p: {a: {k: v for k, v in block.items() if k not in drop} for a, block in by_action.items()}
        for p, by_action in protocols.items()
    }


def calibration_of(protocols: dict) -> list[float]:  # type: ignore[type-arg]
    return [
        cal[k]
        for by_action in protocols.values()
        for block in by_action.values()
        for cal in block["calibration"].values()
        for k in ("brier", "ece", "mean_confidence")
    ]


def test_folds_in_worker_processes_give_the_in_process_numbers(
    study: Path, caplog: pytest.LogCaptureFixture
) -> None:
    """The synthetic study is below PARALLEL_MIN_ROWS, so the threshold is lowered to reach the pool."""
    ds = load_dataset([study])
    serial = EvalConfig(FeatureParams(gap_fill="hold"), max_prior_s=0.1, n_jobs=1)
    parallel = replace(serial, n_jobs=2, parallel_min_rows=0)
    caplog.set_level(logging.INFO, logger="predictor.evaluate")
    one = evaluate(ds, ("kfold5", "participant"), serial, ("hold", "zero"))
    assert not [r for r in caplog.records if "worker processes" in r.getMessage()]
    pooled = evaluate(ds, ("kfold5", "participant"), parallel, ("hold", "zero"))
    assert [r.getMessage() for r in caplog.records if "worker processes" in r.getMessage()] == [
        "26 folds in 2 worker processes"  # (5 + 3) x 2 actions + 5 x 2 for the zero fill
    ]
    assert without_timing(pooled.protocols) == without_timing(one.protocols)
    np.testing.assert_allclose(calibration_of(pooled.protocols), calibration_of(one.protocols), atol=1e-5)
    assert pooled.gap_fill_comparison == one.gap_fill_comparison
    # the profiles' scores come from float32 features, summed in another order when BLAS has one
    # thread per worker: equal to float32 precision (5e-8 apart measured), their argmax the same
    for action, profiles in one.examples.items():
        assert pooled.examples[action].keys() == profiles.keys()
        for episode, scores in profiles.items():
            np.testing.assert_allclose(pooled.examples[action][episode], scores, rtol=0, atol=1e-6)
            assert (pooled.examples[action][episode].argmax(axis=1) == scores.argmax(axis=1)).all()
    with pytest.raises(EvaluationError, match="parallel_min_rows -1"):
        replace(serial, parallel_min_rows=-1)


def test_worker_count_follows_joblib() -> None:
    cores = os.cpu_count() or 1
    assert worker_count(3) == 3 and worker_count(-1) == cores and worker_count(-2) == max(1, cores - 1)
    assert worker_count(-100) == 1
    with pytest.raises(EvaluationError, match="jobs 0"):
        worker_count(0)


def test_saved_models_scored_in_worker_processes_give_the_in_process_numbers(
    study: Path, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    """``evaluate --model`` splits the episodes into parts for the pool, as the folds are."""
    assert train_main([study], tmp_path / "model") == 0
    saved, params, _ = load_models(tmp_path / "model")
    ds = load_dataset([study])
    serial = EvalConfig(params, max_prior_s=0.1, n_jobs=1)
    caplog.set_level(logging.INFO, logger="predictor.evaluate")
    one, one_examples = evaluate_saved(ds, saved, serial)
    pooled, pooled_examples = evaluate_saved(ds, saved, replace(serial, n_jobs=2, parallel_min_rows=0))
    assert [r.getMessage() for r in caplog.records if "worker processes" in r.getMessage()] == [
        "4 parts in 2 worker processes"
    ] * 2  # pick and place
    assert without_timing({"model": pooled}) == without_timing({"model": one})
    np.testing.assert_allclose(calibration_of({"model": pooled}), calibration_of({"model": one}), atol=1e-5)
    assert {a: e.keys() for a, e in pooled_examples.items()} == {a: e.keys() for a, e in one_examples.items()}
