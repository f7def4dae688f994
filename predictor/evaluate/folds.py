"""Cross-validation folds: planned per protocol, run in one pool of worker processes (costliest
first), merged in fold order."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from joblib import Parallel, delayed
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from predictor.dataset import Dataset
from predictor.evaluate.config import RESTRICTION_CHECK_S, EvalConfig, Restriction, SweepResult
from predictor.evaluate.select import INNER_FOLDS, Selection, select_features
from predictor.evaluate.sweep import fit_models, score_sweep
from predictor.progress import stage
from predictor.protocols import Split, splits
from predictor.rows import RowSet
from predictor.workers import worker_count

log = logging.getLogger(__name__)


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
    selection: Selection | None = None
    calibration: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = field(default_factory=dict)


@dataclass(frozen=True)
class Inner:
    """What an inner cross-validation needs: the protocol and each episode's participant."""

    protocol: str
    participants: NDArray[np.str_]


@dataclass(frozen=True)
class Adaptation:
    """The adaptation mode's addition to one fold's training: the held-out participants' first
    trial (``episodes``), ``copies`` times (:func:`predictor.evaluate.sweep.fit_models`)."""

    episodes: NDArray[np.int64]
    copies: int


def _fold(
    rows: RowSet,
    train_eps: NDArray[np.int64],
    test_eps: NDArray[np.int64],
    config: EvalConfig,
    inner: Inner,
    adaptation: Adaptation | None,
    one_thread: bool,
) -> _FoldOutcome:
    """Fit at t_prior = 0 on the training episodes (their feature parameters chosen by an inner
    cross-validation when ``config.feature_grid`` is set), sweep the test ones. ``one_thread``: in
    a worker process, BLAS too gets one thread (the workers already use every core)."""
    with threadpool_limits(limits=1) if one_thread else threadpool_limits(limits=None):
        train_rows, test_rows = rows.rows_of(train_eps), rows.rows_of(test_eps)
        t0 = time.perf_counter()
        selection = None
        if config.feature_grid:
            grid = config.feature_grid
            selection = select_features(
                rows, train_eps, inner.participants, inner.protocol, config.models, grid, config.seed
            )
        adapt_rows, copies = (
            (None, 0) if adaptation is None else (rows.rows_of(adaptation.episodes), adaptation.copies)
        )
        models = fit_models(
            rows, train_rows, config, rows.action, selection.params if selection else None, adapt_rows, copies
        )
        t1 = time.perf_counter()
        n_shifts = config.max_shift + 1
        restriction = None
        if config.restrict_svm and "svm" in models:
            checks = sorted({round(t * config.features.rate_hz) for t in RESTRICTION_CHECK_S})
            restriction = Restriction.empty([s for s in checks if s < n_shifts])
        examples: dict[int, NDArray[np.float64]] = {}
        calibration: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        correct, obj = score_sweep(
            rows, test_rows, models, n_shifts, config.seed, examples, restriction, calibration
        )
    return _FoldOutcome(
        test_eps,
        test_rows,
        correct,
        obj,
        examples,
        restriction,
        t1 - t0,
        time.perf_counter() - t1,
        selection,
        calibration,
    )


@dataclass(frozen=True)
class CrossValidation:
    """One cross-validation to run: an action's rows, the folds of a protocol, a configuration."""

    rows: RowSet
    config: EvalConfig
    folds: tuple[Split, ...]
    inner: Inner
    #: Per fold, what the adaptation mode adds to its training (None: nothing).
    adaptations: tuple[Adaptation | None, ...] | None = None


def plan(dataset: Dataset, rows: RowSet, protocol: str, config: EvalConfig) -> CrossValidation:
    participants = [dataset.participant(e) for e in rows.episodes]
    folds = tuple(splits(protocol, participants, config.n_folds, config.seed))
    return CrossValidation(rows, config, folds, Inner(protocol, np.asarray(participants)))


def run_all(cvs: Sequence[CrossValidation]) -> list[SweepResult]:
    """Every fold of every cross-validation in one pool of worker processes, costliest first, so a
    worker never idles at the end of one cross-validation while the other finishes its last fold
    (five folds on two cores would leave one core idle for a fifth of the time)."""
    jobs = [
        (
            k,
            (
                cv.rows,
                train,
                test,
                cv.config,
                cv.inner,
                None if cv.adaptations is None else cv.adaptations[f],
            ),
        )
        for k, cv in enumerate(cvs)
        for f, (train, test) in enumerate(cv.folds)
    ]
    order = sorted(range(len(jobs)), key=lambda j: -_cost(jobs[j][1]))
    done = dict(zip(order, _run_folds([jobs[j][1] for j in order]), strict=True))
    per_cv: list[list[_FoldOutcome]] = [[] for _ in cvs]
    for j, (k, _) in enumerate(jobs):  # merged in fold order, whatever order they ran in
        per_cv[k].append(done[j])
    return [_merge(cv.rows, cv.config, outs) for cv, outs in zip(cvs, per_cv, strict=True)]


_Job = tuple[RowSet, NDArray[np.int64], NDArray[np.int64], EvalConfig, Inner, Adaptation | None]


def _cost(job: _Job) -> float:
    """A fold's work, roughly: feature values scored over the sweep, plus those fitted on."""
    rows, train_eps, test_eps, config, _, adaptation = job
    width = rows.segments.shape[1] * rows.window + rows.extra.shape[1]
    n_train, n_test = (int(np.isin(rows.episode, e).sum()) for e in (train_eps, test_eps))
    if adaptation is not None:
        n_train += adaptation.copies * int(np.isin(rows.episode, adaptation.episodes).sum())
    fits = 1 + len(config.feature_grid) * INNER_FOLDS
    return float(width * len(config.models) * (n_test * (config.max_shift + 1) + n_train * fits))


def _run_folds(jobs: list[_Job]) -> list[_FoldOutcome]:
    """:func:`_fold` for each job, in order, in one pool of worker processes when that pays."""
    if not jobs:
        return []
    config = jobs[0][3]
    return _pool_map(_fold, jobs, config, max(len(j[0].y) for j in jobs), "folds")


def _pool_map(
    work: Callable[..., _FoldOutcome],
    jobs: Sequence[tuple[Any, ...]],
    config: EvalConfig,
    n_rows: int,
    what: str,
) -> list[_FoldOutcome]:
    """``work(*job, one_thread=...)`` for each job, in order: in one pool of worker processes when
    there are ``config.parallel_min_rows`` candidate rows or more, in this process otherwise."""
    parallel = config.n_jobs != 1 and len(jobs) > 1 and n_rows >= config.parallel_min_rows
    bar = stage(f"{len(jobs)} {what}", len(jobs))
    out: list[_FoldOutcome] = []
    if not parallel:
        for job in jobs:
            out.append(work(*job, one_thread=False))
            bar.advance()
        return out
    workers = min(worker_count(config.n_jobs), len(jobs))
    log.info("%d %s in %d worker processes", len(jobs), what, workers)
    pool = Parallel(n_jobs=workers, backend="loky", batch_size=1, return_as="generator")
    for outcome in pool(delayed(work)(*job, one_thread=True) for job in jobs):
        out.append(outcome)
        bar.advance()
    return out


#: Parts per worker process that :func:`score_saved` splits the episodes into (more parts than
#: workers, so that one slow part does not leave the other workers idle at the end).
PARTS_PER_WORKER = 2


def score_saved(rows: RowSet, models: dict[str, Any], config: EvalConfig) -> SweepResult:
    """Fitted ``models`` scored over the sweep on every episode of ``rows``, no training: the
    episodes split into parts of about equal rows, scored in one pool of worker processes as the
    folds of a cross-validation are (the same numbers as in one process). The example profiles
    come from the first part only. Only the models given are reported (a model directory may hold
    some of the learned ones)."""
    config = replace(config, models=tuple(m for m in config.models if m in models))
    n_eps = len(rows.episodes)
    n_parts = 1
    if config.n_jobs != 1 and len(rows.y) >= config.parallel_min_rows:
        n_parts = max(1, min(n_eps, PARTS_PER_WORKER * worker_count(config.n_jobs)))
    per_episode = np.bincount(rows.episode, minlength=n_eps)
    bounds = np.searchsorted(np.cumsum(per_episode), np.linspace(0, len(rows.y), n_parts + 1)[1:-1])
    parts = [p for p in np.split(np.arange(n_eps), bounds) if len(p)]
    jobs = [(rows, part, models, config, k == 0) for k, part in enumerate(parts)]
    return _merge(rows, config, _pool_map(_score_part, jobs, config, len(rows.y), "parts"))


def _score_part(
    rows: RowSet,
    test_eps: NDArray[np.int64],
    models: dict[str, Any],
    config: EvalConfig,
    keep_examples: bool,
    one_thread: bool,
) -> _FoldOutcome:
    with threadpool_limits(limits=1) if one_thread else threadpool_limits(limits=None):
        test_rows = rows.rows_of(test_eps)
        t0 = time.perf_counter()
        examples: dict[int, NDArray[np.float64]] = {}
        calibration: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        correct, obj = score_sweep(
            rows,
            test_rows,
            models,
            config.max_shift + 1,
            config.seed,
            examples if keep_examples else None,
            calibration=calibration,
        )
    return _FoldOutcome(
        test_eps, test_rows, correct, obj, examples, None, 0.0, time.perf_counter() - t0, None, calibration
    )


def _merge(rows: RowSet, config: EvalConfig, outcomes: list[_FoldOutcome]) -> SweepResult:
    n_eps, n_shifts = len(rows.episodes), config.max_shift + 1
    correct = {n: np.zeros((n_shifts, n_eps), dtype=bool) for n in config.models}
    result = SweepResult(correct, np.zeros(len(rows.y), dtype=bool))
    for fold in outcomes:
        order = np.sort(fold.test_eps)
        for name, c in fold.correct.items():
            correct[name][:, order] = c
        for name, (conf, brier) in fold.calibration.items():
            both = result.calibration.setdefault(name, (np.full(n_eps, np.nan), np.full(n_eps, np.nan)))
            both[0][order], both[1][order] = conf, brier
        result.object_correct[fold.test_rows] = fold.object_correct
        result.examples.update(fold.examples)
        result.fit_s += fold.fit_s
        result.score_s += fold.score_s
        if fold.selection is not None:
            result.selections.append(fold.selection.report())
        if fold.restriction is not None:
            if result.restriction is None:
                result.restriction = Restriction.empty(fold.restriction.shifts)
            result.restriction.add(fold.restriction)
    return result
