"""Every protocol's cross-validation of both actions (:func:`evaluate`), and saved models scored
without one (:func:`evaluate_saved`)."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from predictor.dataset import ACTIONS, Action, Dataset
from predictor.evaluate.config import EvalConfig, SweepResult
from predictor.evaluate.folds import CrossValidation, plan, run_all
from predictor.evaluate.outcome import action_report
from predictor.evaluate.select import feature_grid
from predictor.evaluate.sweep import score_sweep
from predictor.models import (
    LEARNED,
    make_model,
)
from predictor.rows import RowSet, build_rows

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Evaluation:
    """The report's ``protocols`` block, example prediction profiles per action (from the first
    protocol), the gap-filling comparison (``None`` when no fills were asked for) and the
    ``nested`` block (``None`` unless asked for): every protocol again, with each model's feature
    parameters chosen inside each training fold (:mod:`predictor.evaluate.select`)."""

    protocols: dict[str, Any]
    examples: dict[str, dict[int, NDArray[np.float64]]]
    gap_fill_comparison: dict[str, Any] | None
    nested: dict[str, Any] | None = None


def evaluate(
    dataset: Dataset,
    protocols: tuple[str, ...],
    config: EvalConfig,
    gap_fills: tuple[str, ...] = (),
    gap_models: tuple[str, ...] = ("svm", "dwell"),
    nested: bool = False,
) -> Evaluation:
    """Every protocol's cross-validation of both actions and, for each of ``gap_fills``, the accuracy
    at t_prior = 0 (``kfold5``) of ``gap_models`` with tracking gaps filled that way, all folds in one
    pool. The configured fill's comparison is read off the ``kfold5`` sweep at shift 0 when that runs
    (the same folds, models and seed, so the same numbers)."""
    w = config.features.window
    cvs: list[CrossValidation] = []
    keys: list[tuple[str, str, Action]] = []  # (what: sweep, gaps or nested; protocol or fill; action)
    nested_config = replace(config, feature_grid=feature_grid(config.features))
    for action in ACTIONS:
        rows = build_rows(dataset, action, w, config.max_shift)
        for protocol in protocols:
            log.info("%s %s: %d episodes, %d rows", protocol, action, len(rows.episodes), len(rows.y))
            cvs.append(plan(dataset, rows, protocol, config))
            keys.append(("sweep", protocol, action))
            if nested:
                cvs.append(plan(dataset, rows, protocol, nested_config))
                keys.append(("nested", protocol, action))
    chosen = tuple(m for m in gap_models if m in config.models)
    reused = config.features.gap_fill if "kfold5" in protocols else None
    for fill in gap_fills:
        if fill == reused:
            continue
        params = replace(config.features, gap_fill=fill)
        cfg = replace(config, features=params, max_prior_s=0.0, models=chosen, restrict_svm=False)
        for action in ACTIONS:
            cvs.append(plan(dataset, build_rows(dataset, action, w, 0), "kfold5", cfg))
            keys.append(("gaps", fill, action))
    out: dict[str, Any] = {}
    nested_out: dict[str, Any] = {}
    examples: dict[str, dict[int, NDArray[np.float64]]] = {}
    gaps: dict[str, Any] = {}
    for (what, name, action), cv, result in zip(keys, cvs, run_all(cvs), strict=True):
        rows = cv.rows
        if what == "gaps":
            gaps.setdefault(name, {})[action] = _at_zero(rows, result, chosen)
            continue
        if what == "nested":
            block = action_report(rows, result, config.features.rate_hz, dataset)
            nested_out.setdefault(name, {})[action] = block
            continue
        protocol = name
        out.setdefault(protocol, {})[action] = action_report(rows, result, config.features.rate_hz, dataset)
        examples.setdefault(action, result.examples)
        if protocol == "kfold5" and reused in gap_fills:
            gaps.setdefault(reused, {})[action] = _at_zero(rows, result, chosen)
    comparison = {fill: gaps[fill] for fill in gap_fills} if gap_fills else None
    return Evaluation(out, examples, comparison, nested_out if nested else None)


def _at_zero(rows: RowSet, result: SweepResult, models: tuple[str, ...]) -> dict[str, Any]:
    """Accuracy at t_prior = 0 of ``models``, over all episodes and the low-chance ones."""
    low = np.array([e.low_chance for e in rows.episodes], dtype=bool)
    return {
        n: {"all": float(c[0].mean()), "low_chance": float(c[0, low].mean()) if low.any() else None}
        for n, c in result.correct.items()
        if n in models
    }


def evaluate_saved(
    dataset: Dataset,
    models: dict[str, dict[str, Any]],
    config: EvalConfig,
) -> tuple[dict[str, Any], dict[str, dict[int, NDArray[np.float64]]]]:
    """The ``model`` protocol: saved models (and the baselines) scored on every episode, no CV."""
    out: dict[str, Any] = {}
    examples: dict[str, dict[int, NDArray[np.float64]]] = {}
    for action in ACTIONS:
        if action not in models or not dataset.of(action):
            continue
        rows = build_rows(dataset, action, config.features.window, config.max_shift)
        fitted = dict(models[action])
        for name in config.models:
            if name not in fitted and name not in LEARNED:
                fitted[name] = make_model(name, action, config.features).fit(rows.X(0), rows.y)
        t0 = time.perf_counter()
        result_examples: dict[int, NDArray[np.float64]] = {}
        calibration: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        correct, obj = score_sweep(
            rows,
            np.arange(len(rows.y)),
            fitted,
            config.max_shift + 1,
            config.seed,
            result_examples,
            calibration=calibration,
        )
        result = SweepResult(
            correct, obj, 0.0, time.perf_counter() - t0, result_examples, calibration=calibration
        )
        out[action] = action_report(rows, result, config.features.rate_hz, dataset)
        examples[action] = result_examples
    return out, examples
