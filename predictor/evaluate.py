"""Cross-validated evaluation: accuracy against t_prior for every model, the paper's subsets, the report.

Models are fitted on the windows ending at the action (t_prior = 0), as in the paper, and then
scored with the window moved back one sample at a time up to ``max_prior_s``.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from predictor.dataset import ACTIONS, Action, Dataset
from predictor.errors import EvaluationError
from predictor.fast import FastPipeline
from predictor.models import LEARNED, MODELS, FeatureParams, make_model, single_openmp
from predictor.protocols import splits
from predictor.rows import RowSet, build_rows
from predictor.scoring import EpisodeGrid, SharedFeatures

log = logging.getLogger(__name__)

#: Feature values per batch of shifts (bounds memory to ~50 MB of float64 rows per batch).
BATCH_FLOATS = 6_000_000
#: Episodes per fold whose prediction profiles are kept for plotting.
N_EXAMPLES = 1


@dataclass(frozen=True)
class EvalConfig:
    """What to evaluate: feature parameters, the sweep's extent, the models, the seed."""

    features: FeatureParams = field(default_factory=FeatureParams)
    max_prior_s: float = 4.0
    models: tuple[str, ...] = MODELS
    n_folds: int = 5
    seed: int = 0

    def __post_init__(self) -> None:
        unknown = [m for m in self.models if m not in MODELS]
        if unknown:
            raise EvaluationError(f"unknown models {unknown}, expected some of {list(MODELS)}")
        if not 0 <= self.max_prior_s <= 60:
            raise EvaluationError(f"max_prior_s {self.max_prior_s!r}, expected 0..60")

    @property
    def max_shift(self) -> int:
        return round(self.max_prior_s * self.features.rate_hz)


@dataclass
class SweepResult:
    """Per model, a (shifts, episodes) array of correct predictions; per-object accuracy at shift 0."""

    correct: dict[str, NDArray[np.bool_]]
    object_correct: NDArray[np.bool_]
    fit_s: float = 0.0
    score_s: float = 0.0
    #: Example prediction profiles: episode index -> (shifts, candidates) SVM (or first model) scores.
    examples: dict[int, NDArray[np.float64]] = field(default_factory=dict)


def fit_models(
    rows: RowSet, train_rows: NDArray[np.int64], config: EvalConfig, action: Action
) -> dict[str, Any]:
    """Every configured model fitted on the t_prior = 0 windows of ``train_rows``."""
    X, y = rows.X(0, train_rows), rows.y[train_rows]
    with single_openmp():
        return {
            name: make_model(name, action, config.features, config.seed).fit(X, y) for name in config.models
        }


def score_sweep(
    rows: RowSet,
    test_rows: NDArray[np.int64],
    models: dict[str, Any],
    n_shifts: int,
    seed: int = 0,
    examples: dict[int, NDArray[np.float64]] | None = None,
) -> tuple[dict[str, NDArray[np.bool_]], NDArray[np.bool_]]:
    """Correct predictions per model and shift for the test episodes, and the SVM's per-object
    chosen/not-chosen correctness at shift 0 (threshold P = 0.5). Shifts are scored in batches so
    each model sees one large array (per-call overheads, e.g. one pass per tree, are paid once)."""
    grid = EpisodeGrid.of(rows.episode[test_rows], rows.y[test_rows], seed)
    fast = {n: FastPipeline.from_pipeline(m) for n, m in models.items() if n == "svm"}
    shared = SharedFeatures(models, fast)
    correct = {n: np.zeros((n_shifts, len(grid.label_pos)), dtype=bool) for n in models}
    object_correct = np.zeros(len(test_rows), dtype=bool)
    n = len(test_rows)
    width = rows.segments.shape[1] * rows.window + rows.extra.shape[1]
    batch = max(1, BATCH_FLOATS // max(n * width, 1))
    profiled = "svm" if "svm" in models else next(iter(models))
    example_eps: list[int] = (
        [int(e) for e in np.unique(rows.episode[test_rows])[:N_EXAMPLES]] if examples is not None else []
    )
    for e in example_eps:
        if examples is not None:
            examples[int(e)] = np.zeros((n_shifts, int((rows.episode == e).sum())))
    for first in range(0, n_shifts, batch):
        shifts = range(first, min(first + batch, n_shifts))
        X = np.vstack([rows.X(s, test_rows) for s in shifts])
        with single_openmp():
            batch_scores = shared.scores(X)
        for name, s_all in batch_scores.items():
            for k, shift in enumerate(shifts):
                correct[name][shift] = grid.correct(s_all[k * n : (k + 1) * n])
                if name == profiled and examples is not None:
                    for e in example_eps:
                        examples[int(e)][shift] = s_all[k * n : (k + 1) * n][rows.episode[test_rows] == e]
            if first == 0 and name == "svm":
                object_correct = (s_all[:n] >= 0.5) == (rows.y[test_rows] == 1)
    return correct, object_correct


def cross_validate(dataset: Dataset, rows: RowSet, protocol: str, config: EvalConfig) -> SweepResult:
    """Every fold of ``protocol``: fit at t_prior = 0 on the training episodes, sweep the test ones."""
    participants = [dataset.participant(e) for e in rows.episodes]
    n_eps, n_shifts = len(rows.episodes), config.max_shift + 1
    correct = {n: np.zeros((n_shifts, n_eps), dtype=bool) for n in config.models}
    object_correct = np.zeros(len(rows.y), dtype=bool)
    result = SweepResult(correct, object_correct)
    for train_eps, test_eps in splits(protocol, participants, config.n_folds, config.seed):
        train_rows, test_rows = rows.rows_of(train_eps), rows.rows_of(test_eps)
        t0 = time.perf_counter()
        models = fit_models(rows, train_rows, config, rows.action)
        t1 = time.perf_counter()
        fold_correct, fold_obj = score_sweep(rows, test_rows, models, n_shifts, config.seed, result.examples)
        result.fit_s += t1 - t0
        result.score_s += time.perf_counter() - t1
        for name, c in fold_correct.items():
            correct[name][:, np.sort(test_eps)] = c
        object_correct[test_rows] = fold_obj
    return result


def action_report(rows: RowSet, result: SweepResult, rate_hz: float) -> dict[str, Any]:
    """The report's per-action block ``A`` (see docs/predictor.md)."""
    eps = rows.episodes
    n_shifts = next(iter(result.correct.values())).shape[0]
    low = np.array([e.low_chance for e in eps], dtype=bool)
    chance = np.array([e.chance for e in eps])
    positive = float(rows.y.mean())
    report: dict[str, Any] = {
        "t_prior_s": [round(s / rate_hz, 6) for s in range(n_shifts)],
        "accuracy": {n: c.mean(axis=1).round(6).tolist() for n, c in result.correct.items()},
        "chance": float(chance.mean()),
        "chance_uniform": float(np.mean([e.uniform_chance for e in eps])),
        "n_episodes": len(eps),
        "per_object_accuracy": float(result.object_correct.mean()) if "svm" in result.correct else None,
        "per_object_majority": max(positive, 1 - positive),
        "n_objects": len(rows.y),
        "low_chance": {
            "n_episodes": int(low.sum()),
            "chance": float(chance[low].mean()) if low.any() else None,
            "accuracy": {
                n: (c[:, low].mean(axis=1).round(6).tolist() if low.any() else [])
                for n, c in result.correct.items()
            },
        },
        "after_mismatch_episodes": int(sum(e.after_mismatch for e in eps)),
        "duration_s": {
            "mean": float(np.mean([e.duration_ns for e in eps]) / 1e9),
            "sd": float(np.std([e.duration_ns for e in eps]) / 1e9),
        },
        "timing_s": {"fit": round(result.fit_s, 3), "score": round(result.score_s, 3)},
    }
    return report


def evaluate(
    dataset: Dataset,
    protocols: tuple[str, ...],
    config: EvalConfig,
) -> tuple[dict[str, Any], dict[str, dict[int, NDArray[np.float64]]]]:
    """The report's ``protocols`` block for ``dataset``, and example prediction profiles per action
    (from the first protocol)."""
    out: dict[str, Any] = {}
    examples: dict[str, dict[int, NDArray[np.float64]]] = {}
    w = config.features.window
    for action in ACTIONS:
        rows = build_rows(dataset, action, w, config.max_shift)
        for protocol in protocols:
            log.info("%s %s: %d episodes, %d rows", protocol, action, len(rows.episodes), len(rows.y))
            result = cross_validate(dataset, rows, protocol, config)
            out.setdefault(protocol, {})[action] = action_report(rows, result, config.features.rate_hz)
            examples.setdefault(action, result.examples)
    return out, examples


def compare_gap_fills(
    dataset: Dataset,
    config: EvalConfig,
    fills: tuple[str, ...],
    models: tuple[str, ...] = ("svm", "boost", "dwell"),
) -> dict[str, Any]:
    """Accuracy at t_prior = 0 (5-fold over episodes) for each way of filling tracking gaps."""
    out: dict[str, Any] = {}
    for fill in fills:
        params = FeatureParams(
            config.features.sigma_mm, config.features.window_s, config.features.rate_hz, fill
        )
        cfg = EvalConfig(
            params, 0.0, tuple(m for m in models if m in config.models), config.n_folds, config.seed
        )
        for action in ACTIONS:
            rows = build_rows(dataset, action, params.window, 0)
            result = cross_validate(dataset, rows, "kfold5", cfg)
            low = np.array([e.low_chance for e in rows.episodes], dtype=bool)
            out.setdefault(fill, {})[action] = {
                n: {"all": float(c[0].mean()), "low_chance": float(c[0, low].mean()) if low.any() else None}
                for n, c in result.correct.items()
            }
    return out


__all__ = ["LEARNED", "EvalConfig", "action_report", "compare_gap_fills", "cross_validate", "evaluate"]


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
        correct, obj = score_sweep(
            rows, np.arange(len(rows.y)), fitted, config.max_shift + 1, config.seed, result_examples
        )
        result = SweepResult(correct, obj, 0.0, time.perf_counter() - t0, result_examples)
        out[action] = action_report(rows, result, config.features.rate_hz)
        examples[action] = result_examples
    return out, examples
