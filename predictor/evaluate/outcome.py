"""The report's per-action block from a sweep."""

from __future__ import annotations

from typing import Any

import numpy as np

from predictor.breakdown import accuracy_curves, per_setup
from predictor.dataset import Dataset
from predictor.evaluate.config import SweepResult
from predictor.evaluate.select import GAP_GRID, INNER_FOLDS, SIGMA_GRID_MM
from predictor.rows import RowSet

#: Reliability bins of the confidence in the predicted candidate.
CALIBRATION_BINS = 10
#: Anticipation: the earliest t_prior at which accuracy falls below each of these.
ANTICIPATION_LEVELS = (0.8, 0.6)


def calibration(confidence: np.ndarray, brier: np.ndarray, correct: np.ndarray) -> dict[str, Any]:
    """Held-out calibration at t_prior = 0: the mean multi-class Brier score, the expected
    calibration error of the confidence in the predicted candidate (equal-width bins, weighted by
    their episodes) and the reliability diagram's points, from each episode's confidence, Brier
    score and whether its prediction was right."""
    keep = np.isfinite(confidence)
    conf, b = confidence[keep], brier[keep]
    right = np.asarray(correct[keep], dtype=float)
    edges = np.linspace(0.0, 1.0, CALIBRATION_BINS + 1)
    which = np.clip(np.digitize(conf, edges[1:-1]), 0, CALIBRATION_BINS - 1)
    bins = []
    ece = 0.0
    for k in range(CALIBRATION_BINS):
        m = which == k
        if not m.any():
            continue
        c, a = float(conf[m].mean()), float(right[m].mean())
        ece += m.sum() / len(conf) * abs(c - a)
        bins.append(
            {
                "from": float(edges[k]),
                "to": float(edges[k + 1]),
                "confidence": c,
                "accuracy": a,
                "n": int(m.sum()),
            }
        )
    return {
        "brier": round(float(b.mean()), 6) if len(b) else None,
        "ece": round(ece, 6) if len(b) else None,
        "mean_confidence": round(float(conf.mean()), 6) if len(conf) else None,
        "reliability": bins,
        "n_episodes": len(conf),
    }


def anticipation(curve: list[float | None], t_prior_s: list[float]) -> dict[str, float | None]:
    """For each level, the earliest t_prior whose accuracy is below it (None: never in the sweep)."""
    out: dict[str, float | None] = {}
    for level in ANTICIPATION_LEVELS:
        t = next((t for t, a in zip(t_prior_s, curve, strict=False) if a is not None and a < level), None)
        out[f"below_{round(100 * level)}"] = t
    return out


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
    if result.calibration:
        report["calibration"] = {
            name: calibration(conf, brier, result.correct[name][0])
            for name, (conf, brier) in result.calibration.items()
        }
    report["anticipation_s"] = {
        name: anticipation(report["accuracy"][name], report["t_prior_s"]) for name in result.correct
    }
    report["low_chance"]["anticipation_s"] = {
        name: anticipation(curve, report["t_prior_s"])
        for name, curve in report["low_chance"]["accuracy"].items()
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
