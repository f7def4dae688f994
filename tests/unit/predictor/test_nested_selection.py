"""Feature parameters chosen inside each training fold (``evaluate --nested``), never on the test fold."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from predictor.cli import evaluate_main
from predictor.episodes import load_dataset
from predictor.evaluate.select import GAP_GRID, SIGMA_GRID_MM, depends_on, feature_grid, select_features
from predictor.models import FeatureParams
from predictor.protocols import splits
from predictor.rows import build_rows

MODELS = ("svm", "nearest", "dwell")


def test_the_grid_starts_with_the_tasks_default_and_models_see_only_what_they_use() -> None:
    base = FeatureParams(sigma_mm=32.0, gap_fill="zero")
    grid = feature_grid(base)
    assert grid[0] == base and len(grid) == len(SIGMA_GRID_MM) * len(GAP_GRID) == len(set(grid))
    assert {depends_on("nearest", p) for p in grid} == {()}
    assert len({depends_on("dwell", p) for p in grid}) == len(SIGMA_GRID_MM)
    assert len({depends_on("svm", p) for p in grid}) == len(grid)


def test_the_selection_depends_on_the_training_fold_alone(study: Path) -> None:
    """Scrambling the test fold's gaze changes nothing the inner cross-validation chooses."""
    dataset = load_dataset([study])
    rows = build_rows(dataset, "pick", 75, 0)
    participants = np.array([dataset.participant(e) for e in rows.episodes])
    train, test = next(splits("participant", participants.tolist(), 3))
    grid = feature_grid(FeatureParams(window_s=1.0))
    chosen = select_features(rows, train, participants, "participant", MODELS, grid)
    scrambled = rows.segments.copy()
    rng = np.random.default_rng(0)
    test_rows = rows.rows_of(test)
    scrambled[test_rows] = rng.uniform(0, 400, scrambled[test_rows].shape).astype(np.float32)
    scrambled_rows = replace(rows, segments=scrambled)
    again = select_features(scrambled_rows, train, participants, "participant", MODELS, grid)
    assert again == chosen
    # the inner accuracies are real measurements: the learned model's differ across the grid
    assert len(set(chosen.inner_accuracy["svm"].values())) > 1 and chosen.inner_accuracy["nearest"] == {}


def test_nested_report_has_both_and_says_what_each_fold_chose(study: Path, tmp_path: Path) -> None:
    code = evaluate_main(
        [study], tmp_path, "participant", None, max_prior_s=0.1, compare_gaps=False, window_s=1.0, nested=True
    )
    assert code == 0
    report = json.loads((tmp_path / "report.json").read_text())
    assert set(report["protocols"]) == set(report["nested"]) == {"participant"}
    for action in ("pick", "place"):
        fixed, nested = report["protocols"]["participant"][action], report["nested"]["participant"][action]
        assert "feature_selection" not in fixed
        sel = nested["feature_selection"]
        assert len(sel["per_fold"]) == 3  # one per held-out participant of the 3
        for fold in sel["per_fold"]:
            for model in ("svm", "boost", "dwell"):
                assert fold[model]["sigma_mm"] in SIGMA_GRID_MM and fold[model]["gap_fill"] in GAP_GRID
        assert nested["n_episodes"] == fixed["n_episodes"]
        # nearest depends on neither: the same predictions with or without the selection
        assert nested["accuracy"]["nearest"] == fixed["accuracy"]["nearest"]
