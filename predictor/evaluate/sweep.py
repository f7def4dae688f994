"""Fitting the models at t_prior = 0 and scoring them with the window moved back, shift by shift."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from predictor.dataset import Action
from predictor.evaluate.config import BATCH_FLOATS, N_EXAMPLES, EvalConfig, Restriction
from predictor.models import LEARNED, FeatureParams, fit_model, single_openmp
from predictor.rows import RowSet
from predictor.scoring import EpisodeGrid, SweepScorer


def fit_models(
    rows: RowSet,
    train_rows: NDArray[np.int64],
    config: EvalConfig,
    action: Action,
    params: dict[str, FeatureParams] | None = None,
    adapt_rows: NDArray[np.int64] | None = None,
    copies: int = 0,
) -> dict[str, Any]:
    """Every configured model fitted on the t_prior = 0 windows of ``train_rows`` (those of
    episodes with a target among their candidates: :meth:`RowSet.trainable`), with its ``params``
    (default: ``config.features`` for all); the joint model on the windows at each of
    ``config.joint_priors_s``. ``adapt_rows`` (the adaptation mode: the new participant's first
    trial) are added ``copies`` times, each copy its own episodes, so that they weigh as much as
    ``copies`` times their number of other people's episodes."""
    chosen = params or {}
    at_action: tuple[int, ...] = (0,)
    sets = {at_action: training_set(rows, train_rows, at_action, adapt_rows, copies)}
    if "joint" in config.models and config.joint_shifts not in sets:
        sets[config.joint_shifts] = training_set(rows, train_rows, config.joint_shifts, adapt_rows, copies)
    with single_openmp():
        return {
            name: fit_model(
                name,
                action,
                chosen.get(name, config.features),
                *sets[config.joint_shifts if name == "joint" else at_action],
                config.seed,
            )
            for name in config.models
        }


def training_set(
    rows: RowSet,
    train_rows: NDArray[np.int64],
    shifts: tuple[int, ...],
    adapt_rows: NDArray[np.int64] | None = None,
    copies: int = 0,
) -> tuple[NDArray[np.float32], NDArray[np.int64], NDArray[np.int64]]:
    """(X, y, episode) to fit on: the trainable ``train_rows`` at each of ``shifts``
    (:meth:`RowSet.at_shifts`), and ``copies`` copies of the trainable ``adapt_rows``, each copy
    its own episodes."""
    X, y, groups = rows.at_shifts(rows.trainable(train_rows), shifts)
    if adapt_rows is not None and copies > 0 and len(adapt_rows):
        Xa, ya, ga = rows.at_shifts(rows.trainable(adapt_rows), shifts)
        span = len(rows.episodes) * len(shifts)
        X = np.vstack([X, *[Xa] * copies])
        y = np.concatenate([y, *[ya] * copies])
        groups = np.concatenate([groups, *[ga + (k + 1) * span for k in range(copies)]])
    return X, y, groups


def score_sweep(
    rows: RowSet,
    test_rows: NDArray[np.int64],
    models: dict[str, Any],
    n_shifts: int,
    seed: int = 0,
    examples: dict[int, NDArray[np.float64]] | None = None,
    restriction: Restriction | None = None,
    calibration: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] | None = None,
) -> tuple[dict[str, NDArray[np.bool_]], NDArray[np.bool_]]:
    """Correct predictions per model and shift for the test episodes, and the SVM's per-object
    chosen/not-chosen correctness at shift 0 (threshold P = 0.5). Shifts are scored in batches so
    each model sees one large array (per-call overheads, e.g. one pass per tree, are paid once).

    With ``restriction`` (and an SVM), the SVM scores only the valid candidates (:attr:`RowSet.valid`)
    at shifts > 0, the others get P = 0; shift 0 is scored in full (the exact model), and at
    ``restriction.shifts`` the SVM is also scored in full to count what the restriction changes.

    ``calibration``: filled with, per learned model, each test episode's confidence in its
    prediction and its Brier score at t_prior = 0 (:meth:`EpisodeGrid.confidence`)."""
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
            if shifts[0] == 0 and calibration is not None and name in LEARNED:
                calibration[name] = grid.confidence(s_all[:n])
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
