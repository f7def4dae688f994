"""Cross-validated evaluation: accuracy against t_prior for every model, the paper's subsets, the report.

Models are fitted on the windows ending at the action (t_prior = 0), as in the paper, and then
scored with the window moved back one sample at a time up to ``max_prior_s``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from joblib import Parallel, delayed
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from predictor.breakdown import per_setup
from predictor.dataset import ACTIONS, Action, Dataset
from predictor.errors import EvaluationError
from predictor.models import (
    LEARNED,
    MODELS,
    FeatureParams,
    fit_model,
    make_model,
    single_openmp,
)
from predictor.protocols import Split, splits
from predictor.rows import RowSet, build_rows
from predictor.scoring import EpisodeGrid, SweepScorer
from predictor.workers import worker_count

log = logging.getLogger(__name__)

#: Feature values per batch of shifts (bounds memory to ~64 MB of float32 features per batch).
BATCH_FLOATS = 16_000_000
#: Below this many candidate rows the folds run in this process: starting worker processes (about
#: 2 s each) would cost more than they save. The 16 x 3 study has 2,988 pick and 21,888 place rows.
PARALLEL_MIN_ROWS = 2_000
#: Where the restricted SVM is also scored on every candidate, to measure what the restriction changes.
RESTRICTION_CHECK_S = (0.0, 1.0, 2.0, 3.0, 4.0)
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
    #: At t_prior > 0, score the SVM only on candidates that can be chosen (see docs/predictor.md).
    restrict_svm: bool = False
    #: Worker processes for the folds (joblib's convention: -1 = one per core).
    n_jobs: int = -1
    #: The folds go to worker processes only when a cross-validation has this many candidate rows.
    parallel_min_rows: int = PARALLEL_MIN_ROWS

    def __post_init__(self) -> None:
        unknown = [m for m in self.models if m not in MODELS]
        if unknown:
            raise EvaluationError(f"unknown models {unknown}, expected some of {list(MODELS)}")
        if not 0 <= self.max_prior_s <= 60:
            raise EvaluationError(f"max_prior_s {self.max_prior_s!r}, expected 0..60")
        if self.parallel_min_rows < 0:
            raise EvaluationError(f"parallel_min_rows {self.parallel_min_rows!r}, expected >= 0")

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
    #: The restricted SVM against the full one at ``RESTRICTION_CHECK_S`` (None: not restricted).
    restriction: Restriction | None = None


@dataclass
class Restriction:
    """Counts at each checked shift: episodes, equal argmax, correct with all candidates scored,
    correct with only the valid ones scored."""

    shifts: list[int]
    n: NDArray[np.int64]
    agree: NDArray[np.int64]
    correct_full: NDArray[np.int64]
    correct_restricted: NDArray[np.int64]

    @classmethod
    def empty(cls, shifts: list[int]) -> Restriction:
        return cls(shifts, *(np.zeros(len(shifts), dtype=np.int64) for _ in range(4)))

    def add(self, other: Restriction) -> None:
        for name in ("n", "agree", "correct_full", "correct_restricted"):
            getattr(self, name)[:] += getattr(other, name)

    def report(self, rate_hz: float) -> dict[str, Any]:
        n = np.maximum(self.n, 1)
        return {
            "enabled": True,
            "t_prior_s": [round(s / rate_hz, 6) for s in self.shifts],
            "agreement": (self.agree / n).round(6).tolist(),
            "accuracy_full": (self.correct_full / n).round(6).tolist(),
            "accuracy_restricted": (self.correct_restricted / n).round(6).tolist(),
        }


def fit_models(
    rows: RowSet, train_rows: NDArray[np.int64], config: EvalConfig, action: Action
) -> dict[str, Any]:
    """Every configured model fitted on the t_prior = 0 windows of ``train_rows``."""
    X, y, groups = rows.X(0, train_rows), rows.y[train_rows], rows.episode[train_rows]
    with single_openmp():
        return {
            name: fit_model(name, action, config.features, X, y, groups, config.seed)
            for name in config.models
        }


def score_sweep(
    rows: RowSet,
    test_rows: NDArray[np.int64],
    models: dict[str, Any],
    n_shifts: int,
    seed: int = 0,
    examples: dict[int, NDArray[np.float64]] | None = None,
    restriction: Restriction | None = None,
) -> tuple[dict[str, NDArray[np.bool_]], NDArray[np.bool_]]:
    """Correct predictions per model and shift for the test episodes, and the SVM's per-object
    chosen/not-chosen correctness at shift 0 (threshold P = 0.5). Shifts are scored in batches so
    each model sees one large array (per-call overheads, e.g. one pass per tree, are paid once).

    With ``restriction`` (and an SVM), the SVM scores only the valid candidates (:attr:`RowSet.valid`)
    at shifts > 0, the others get P = 0; shift 0 is scored in full (the exact model), and at
    ``restriction.shifts`` the SVM is also scored in full to count what the restriction changes."""
    grid = EpisodeGrid.of(rows.episode[test_rows], rows.y[test_rows], seed)
    scorer = SweepScorer(rows, test_rows, models)
    restricted = restriction is not None and "svm" in models
    valid = rows.valid[test_rows] if restricted else None
    correct = {n: np.zeros((n_shifts, len(grid.label_pos)), dtype=bool) for n in models}
    object_correct = np.zeros(len(test_rows), dtype=bool)
    n = len(test_rows)
    width = rows.segments.shape[1] * rows.window + rows.extra.shape[1]
    batch = max(1, BATCH_FLOATS // max(n * width, 1))
    profiled = "svm" if "svm" in models else next(iter(models))
    example_eps: list[int] = (
        [int(e) for e in np.unique(rows.episode[test_rows])[:N_EXAMPLES]] if examples is not None else []
    )
    masks = {e: rows.episode[test_rows] == e for e in example_eps}
    if examples is not None:
        for e in example_eps:
            examples[e] = np.zeros((n_shifts, int(masks[e].sum())))
    # shift 0 on its own: every candidate is scored there (the exact model, per-object accuracy)
    batches = [range(0, 1), *(range(f, min(f + batch, n_shifts)) for f in range(1, n_shifts, batch))]
    for shifts in batches:
        if not len(shifts):
            continue
        with single_openmp():
            batch_scores = scorer.scores(shifts, None if shifts[0] == 0 else valid)
        for name, s_all in batch_scores.items():
            for k, shift in enumerate(shifts):
                s_k = s_all[k * n : (k + 1) * n]
                correct[name][shift] = grid.correct(s_k)
                if name == profiled and examples is not None:
                    for e in example_eps:
                        examples[e][shift] = s_k[masks[e]]
            if shifts[0] == 0 and name == "svm":
                object_correct = (s_all[:n] >= 0.5) == (rows.y[test_rows] == 1)
    if restriction is not None and valid is not None:
        _check_restriction(scorer, grid, valid, restriction)
    return correct, object_correct


def _check_restriction(
    scorer: SweepScorer, grid: EpisodeGrid, valid: NDArray[np.bool_], restriction: Restriction
) -> None:
    """Score the SVM on every candidate at ``restriction.shifts`` and count what the restriction changes."""
    full = scorer.scores(restriction.shifts, names=("svm",))["svm"]
    n = len(valid)
    for k in range(len(restriction.shifts)):
        s_full = full[k * n : (k + 1) * n]
        p_full = grid.predict(s_full)
        p_restricted = grid.predict(np.where(valid, s_full, 0.0))
        restriction.n[k] += len(p_full)
        restriction.agree[k] += int((p_full == p_restricted).sum())
        restriction.correct_full[k] += int((p_full == grid.label_pos).sum())
        restriction.correct_restricted[k] += int((p_restricted == grid.label_pos).sum())


@dataclass(frozen=True)
class _FoldOutcome:
    test_eps: NDArray[np.int64]
    test_rows: NDArray[np.int64]
    correct: dict[str, NDArray[np.bool_]]
    object_correct: NDArray[np.bool_]
    examples: dict[int, NDArray[np.float64]]
    restriction: Restriction | None
    fit_s: float
    score_s: float


def _fold(
    rows: RowSet,
    train_eps: NDArray[np.int64],
    test_eps: NDArray[np.int64],
    config: EvalConfig,
    one_thread: bool,
) -> _FoldOutcome:
    """Fit at t_prior = 0 on the training episodes, sweep the test ones. ``one_thread``: in a worker
    process, BLAS too gets one thread (the workers already use every core)."""
    with threadpool_limits(limits=1) if one_thread else threadpool_limits(limits=None):
        train_rows, test_rows = rows.rows_of(train_eps), rows.rows_of(test_eps)
        t0 = time.perf_counter()
        models = fit_models(rows, train_rows, config, rows.action)
        t1 = time.perf_counter()
        n_shifts = config.max_shift + 1
        restriction = None
        if config.restrict_svm and "svm" in models:
            checks = sorted({round(t * config.features.rate_hz) for t in RESTRICTION_CHECK_S})
            restriction = Restriction.empty([s for s in checks if s < n_shifts])
        examples: dict[int, NDArray[np.float64]] = {}
        correct, obj = score_sweep(rows, test_rows, models, n_shifts, config.seed, examples, restriction)
    return _FoldOutcome(
        test_eps, test_rows, correct, obj, examples, restriction, t1 - t0, time.perf_counter() - t1
    )


@dataclass(frozen=True)
class CrossValidation:
    """One cross-validation to run: an action's rows, the folds of a protocol, a configuration."""

    rows: RowSet
    config: EvalConfig
    folds: tuple[Split, ...]


def plan(dataset: Dataset, rows: RowSet, protocol: str, config: EvalConfig) -> CrossValidation:
    participants = [dataset.participant(e) for e in rows.episodes]
    return CrossValidation(rows, config, tuple(splits(protocol, participants, config.n_folds, config.seed)))


def run_all(cvs: Sequence[CrossValidation]) -> list[SweepResult]:
    """Every fold of every cross-validation in one pool of worker processes, costliest first, so a
    worker never idles at the end of one cross-validation while the other finishes its last fold
    (five folds on two cores would leave one core idle for a fifth of the time)."""
    jobs = [(k, (cv.rows, train, test, cv.config)) for k, cv in enumerate(cvs) for train, test in cv.folds]
    order = sorted(range(len(jobs)), key=lambda j: -_cost(jobs[j][1]))
    done = dict(zip(order, _run_folds([jobs[j][1] for j in order]), strict=True))
    per_cv: list[list[_FoldOutcome]] = [[] for _ in cvs]
    for j, (k, _) in enumerate(jobs):  # merged in fold order, whatever order they ran in
        per_cv[k].append(done[j])
    return [_merge(cv.rows, cv.config, outs) for cv, outs in zip(cvs, per_cv, strict=True)]


_Job = tuple[RowSet, NDArray[np.int64], NDArray[np.int64], EvalConfig]


def _cost(job: _Job) -> float:
    """A fold's work, roughly: feature values scored over the sweep, plus those fitted on."""
    rows, train_eps, test_eps, config = job
    width = rows.segments.shape[1] * rows.window + rows.extra.shape[1]
    n_train, n_test = (int(np.isin(rows.episode, e).sum()) for e in (train_eps, test_eps))
    return float(width * len(config.models) * (n_test * (config.max_shift + 1) + n_train))


def _run_folds(jobs: list[_Job]) -> list[_FoldOutcome]:
    """:func:`_fold` for each job, in order, in one pool of worker processes when that pays."""
    if not jobs:
        return []
    config = jobs[0][3]
    parallel = (
        config.n_jobs != 1 and len(jobs) > 1 and max(len(j[0].y) for j in jobs) >= config.parallel_min_rows
    )
    if not parallel:
        return [_fold(*job, one_thread=False) for job in jobs]
    workers = min(worker_count(config.n_jobs), len(jobs))
    log.info("%d folds in %d worker processes", len(jobs), workers)
    pool = Parallel(n_jobs=workers, backend="loky", batch_size=1)
    return list(pool(delayed(_fold)(*job, one_thread=True) for job in jobs))


def _merge(rows: RowSet, config: EvalConfig, outcomes: list[_FoldOutcome]) -> SweepResult:
    n_eps, n_shifts = len(rows.episodes), config.max_shift + 1
    correct = {n: np.zeros((n_shifts, n_eps), dtype=bool) for n in config.models}
    result = SweepResult(correct, np.zeros(len(rows.y), dtype=bool))
    for fold in outcomes:
        for name, c in fold.correct.items():
            correct[name][:, np.sort(fold.test_eps)] = c
        result.object_correct[fold.test_rows] = fold.object_correct
        result.examples.update(fold.examples)
        result.fit_s += fold.fit_s
        result.score_s += fold.score_s
        if fold.restriction is not None:
            if result.restriction is None:
                result.restriction = Restriction.empty(fold.restriction.shifts)
            result.restriction.add(fold.restriction)
    return result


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
        "svm_restriction": (
            result.restriction.report(rate_hz) if result.restriction is not None else {"enabled": False}
        ),
    }
    setups = per_setup(dataset, rows, result.correct) if dataset is not None else None
    if setups is not None:
        report["per_setup"] = setups
    return report


@dataclass(frozen=True)
class Evaluation:
    """The report's ``protocols`` block, example prediction profiles per action (from the first
    protocol), and the gap-filling comparison (``None`` when no fills were asked for)."""

    protocols: dict[str, Any]
    examples: dict[str, dict[int, NDArray[np.float64]]]
    gap_fill_comparison: dict[str, Any] | None


def evaluate(
    dataset: Dataset,
    protocols: tuple[str, ...],
    config: EvalConfig,
    gap_fills: tuple[str, ...] = (),
    gap_models: tuple[str, ...] = ("svm", "dwell"),
) -> Evaluation:
    """Every protocol's cross-validation of both actions and, for each of ``gap_fills``, the accuracy
    at t_prior = 0 (``kfold5``) of ``gap_models`` with tracking gaps filled that way, all folds in one
    pool. The configured fill's comparison is read off the ``kfold5`` sweep at shift 0 when that runs
    (the same folds, models and seed, so the same numbers)."""
    w = config.features.window
    cvs: list[CrossValidation] = []
    keys: list[tuple[bool, str, Action]] = []  # (a gap-fill comparison?, protocol or fill, action)
    for action in ACTIONS:
        rows = build_rows(dataset, action, w, config.max_shift)
        for protocol in protocols:
            log.info("%s %s: %d episodes, %d rows", protocol, action, len(rows.episodes), len(rows.y))
            cvs.append(plan(dataset, rows, protocol, config))
            keys.append((False, protocol, action))
    chosen = tuple(m for m in gap_models if m in config.models)
    reused = config.features.gap_fill if "kfold5" in protocols else None
    for fill in gap_fills:
        if fill == reused:
            continue
        params = replace(config.features, gap_fill=fill)
        cfg = replace(config, features=params, max_prior_s=0.0, models=chosen, restrict_svm=False)
        for action in ACTIONS:
            cvs.append(plan(dataset, build_rows(dataset, action, w, 0), "kfold5", cfg))
            keys.append((True, fill, action))
    out: dict[str, Any] = {}
    examples: dict[str, dict[int, NDArray[np.float64]]] = {}
    gaps: dict[str, Any] = {}
    for (is_gap, name, action), cv, result in zip(keys, cvs, run_all(cvs), strict=True):
        rows = cv.rows
        if is_gap:
            gaps.setdefault(name, {})[action] = _at_zero(rows, result, chosen)
            continue
        protocol = name
        out.setdefault(protocol, {})[action] = action_report(rows, result, config.features.rate_hz, dataset)
        examples.setdefault(action, result.examples)
        if protocol == "kfold5" and reused in gap_fills:
            gaps.setdefault(reused, {})[action] = _at_zero(rows, result, chosen)
    comparison = {fill: gaps[fill] for fill in gap_fills} if gap_fills else None
    return Evaluation(out, examples, comparison)


def _at_zero(rows: RowSet, result: SweepResult, models: tuple[str, ...]) -> dict[str, Any]:
    """Accuracy at t_prior = 0 of ``models``, over all episodes and the low-chance ones."""
    low = np.array([e.low_chance for e in rows.episodes], dtype=bool)
    return {
        n: {"all": float(c[0].mean()), "low_chance": float(c[0, low].mean()) if low.any() else None}
        for n, c in result.correct.items()
        if n in models
    }


__all__ = ["LEARNED", "EvalConfig", "Evaluation", "action_report", "evaluate", "plan", "run_all"]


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
        out[action] = action_report(rows, result, config.features.rate_hz, dataset)
        examples[action] = result_examples
    return out, examples
