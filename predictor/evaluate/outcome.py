"""The report's per-action block from a sweep."""

from __future__ import annotations

from typing import Any

import numpy as np

from predictor.breakdown import accuracy_curves, per_setup
from predictor.dataset import Dataset
from predictor.evaluate.config import SweepResult
from predictor.evaluate.select import GAP_GRID, INNER_FOLDS, SIGMA_GRID_MM
from predictor.rows import RowSet


def action_report(
    rows: RowSet, result: SweepResult, rate_hz: float, dataset: Dataset | None = None
) -> dict[str, Any]:
    """The report's per-action block ``A`` (see docs/predictor.md); with ``dataset``, also
    ``per_setup`` when its recordings say how gaze was recorded."""
    eps = rows.episodes
    n_shifts = next(iter(result.correct.values())).shape[0]
    low = np.array([e.low_chance for e in eps], dtype=bool)
    chance = np.array([e.chance for e in eps])
    positive = float(rows.y.mean())
    scored = rows.scored(n_shifts)
    report: dict[str, Any] = {
        "t_prior_s": [round(s / rate_hz, 6) for s in range(n_shifts)],
        "accuracy": accuracy_curves(result.correct, scored),
        "n_scored": scored.sum(axis=1).tolist(),
        "n_not_yet_known": (~scored).sum(axis=1).tolist(),
        "n_target_not_candidate": int(sum(e.label < 0 for e in eps)),
        "chance": float(chance.mean()),
        "chance_uniform": float(np.mean([e.uniform_chance for e in eps])),
        "n_episodes": len(eps),
        "per_object_accuracy": float(result.object_correct.mean()) if "svm" in result.correct else None,
        "per_object_majority": max(positive, 1 - positive),
        "n_objects": len(rows.y),
        "low_chance": {
            "n_episodes": int(low.sum()),
            "chance": float(chance[low].mean()) if low.any() else None,
            "accuracy": accuracy_curves(result.correct, scored, low),
            "n_scored": (scored & low[None, :]).sum(axis=1).tolist(),
        },
        "after_mismatch_episodes": int(sum(e.after_mismatch for e in eps)),
        "duration_s": {
            "mean": float(np.mean([e.duration_ns for e in eps]) / 1e9),
            "sd": float(np.std([e.duration_ns for e in eps]) / 1e9),
        },
        "timing_s": {"fit": round(result.fit_s, 3), "score": round(result.score_s, 3)},
        "svm_restriction": (
            result.restriction.report(rate_hz) if result.restriction is not None else {"enabled": False}
        ),
    }
    if result.selections:
        report["feature_selection"] = {
            "sigma_grid_mm": list(SIGMA_GRID_MM),
            "gap_grid": list(GAP_GRID),
            "inner_folds": INNER_FOLDS,
            "per_fold": result.selections,
        }
    setups = per_setup(dataset, rows, result.correct) if dataset is not None else None
    if setups is not None:
        report["per_setup"] = setups
    return report
