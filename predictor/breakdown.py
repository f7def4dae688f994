"""The evaluation of :mod:`predictor.evaluate`, with the report's per-setup breakdown.

Recordings may say how gaze was recorded (GAIPAT's metadata ``setup``: ``remote`` or
``head_mounted``). Each action block ``A`` of the report then gets
``A["per_setup"] = {setup: {"accuracy": {model: [...]}, "chance", "chance_uniform", "n_episodes",
"low_chance": {"n_episodes", "chance", "accuracy"}}}``, from the same folds as the pooled figures
(models are not refitted per setup). Recordings without a setup give no ``per_setup``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from predictor.dataset import ACTIONS, Dataset
from predictor.evaluate import EvalConfig, SweepResult, action_report, cross_validate, score_sweep
from predictor.models import LEARNED, make_model
from predictor.rows import RowSet, build_rows

Examples = dict[str, dict[int, NDArray[np.float64]]]


def _accuracy(correct: dict[str, NDArray[np.bool_]], mask: NDArray[np.bool_]) -> dict[str, list[float]]:
    return {n: (c[:, mask].mean(axis=1).round(6).tolist() if mask.any() else []) for n, c in correct.items()}


def per_setup(dataset: Dataset, rows: RowSet, result: SweepResult) -> dict[str, Any] | None:
    """Accuracy per recording setup of ``rows``' episodes (None when no recording gives one)."""
    setups = np.array([dataset.setup(e) for e in rows.episodes])
    if not any(setups):
        return None
    low = np.array([e.low_chance for e in rows.episodes], dtype=bool)
    chance = np.array([e.chance for e in rows.episodes])
    uniform = np.array([e.uniform_chance for e in rows.episodes])
    out: dict[str, Any] = {}
    for setup in sorted(set(setups)):
        mask = setups == setup
        both = mask & low
        out[setup or "unknown"] = {
            "accuracy": _accuracy(result.correct, mask),
            "chance": float(chance[mask].mean()),
            "chance_uniform": float(uniform[mask].mean()),
            "n_episodes": int(mask.sum()),
            "low_chance": {
                "n_episodes": int(both.sum()),
                "chance": float(chance[both].mean()) if both.any() else None,
                "accuracy": _accuracy(result.correct, both),
            },
        }
    return out


def _block(dataset: Dataset, rows: RowSet, result: SweepResult, rate_hz: float) -> dict[str, Any]:
    block = action_report(rows, result, rate_hz)
    setups = per_setup(dataset, rows, result)
    if setups is not None:
        block["per_setup"] = setups
    return block


def evaluate(
    dataset: Dataset, protocols: tuple[str, ...], config: EvalConfig
) -> tuple[dict[str, Any], Examples]:
    """:func:`predictor.evaluate.evaluate` with ``per_setup`` in every action block."""
    out: dict[str, Any] = {}
    examples: Examples = {}
    for action in ACTIONS:
        rows = build_rows(dataset, action, config.features.window, config.max_shift)
        for protocol in protocols:
            result = cross_validate(dataset, rows, protocol, config)
            out.setdefault(protocol, {})[action] = _block(dataset, rows, result, config.features.rate_hz)
            examples.setdefault(action, result.examples)
    return out, examples


def evaluate_saved(
    dataset: Dataset, models: dict[str, dict[str, Any]], config: EvalConfig
) -> tuple[dict[str, Any], Examples]:
    """:func:`predictor.evaluate.evaluate_saved` with ``per_setup`` in every action block."""
    out: dict[str, Any] = {}
    examples: Examples = {}
    for action in ACTIONS:
        if action not in models or not dataset.of(action):
            continue
        rows = build_rows(dataset, action, config.features.window, config.max_shift)
        fitted = dict(models[action])
        for name in config.models:
            if name not in fitted and name not in LEARNED:
                fitted[name] = make_model(name, action, config.features).fit(rows.X(0), rows.y)
        t0 = time.perf_counter()
        kept: dict[int, NDArray[np.float64]] = {}
        correct, obj = score_sweep(
            rows, np.arange(len(rows.y)), fitted, config.max_shift + 1, config.seed, kept
        )
        result = SweepResult(correct, obj, 0.0, time.perf_counter() - t0, kept)
        out[action] = _block(dataset, rows, result, config.features.rate_hz)
        examples[action] = kept
    return out, examples
