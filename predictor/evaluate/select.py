"""Feature parameters chosen inside each training fold (nested), never on the folds that are reported.

``blockcopy evaluate --nested`` runs every protocol a second time. In each outer fold, each model's
VAP σ and gap reading are chosen from :data:`SIGMA_GRID_MM` x :data:`GAP_GRID` by an inner
cross-validation of the same protocol (:data:`INNER_FOLDS` folds) over the outer fold's training
episodes only, by accuracy at t_prior = 0; the model is then fitted on the whole training fold with
the chosen values and swept on the test fold as usual. A model only sees the parameters it depends
on: ``nearest`` none, ``dwell`` σ, the learned models both. Exact ties keep the task's default (the
first candidate), then the grid's order.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from predictor.dataset import Action
from predictor.models import FeatureParams, fit_model, scores, single_openmp
from predictor.protocols import splits
from predictor.rows import RowSet
from predictor.scoring import EpisodeGrid

SIGMA_GRID_MM = (20.0, 32.0, 45.0, 60.0)
GAP_GRID = ("hold", "zero")
INNER_FOLDS = 3


def feature_grid(base: FeatureParams) -> tuple[FeatureParams, ...]:
    """``base`` first, then every σ x gap reading of the grid (window and rate as ``base``)."""
    grid = [replace(base, sigma_mm=s, gap_fill=g) for s in SIGMA_GRID_MM for g in GAP_GRID]
    return (base, *(p for p in grid if p != base))


def depends_on(name: str, params: FeatureParams) -> tuple[Any, ...]:
    """The part of ``params`` that changes model ``name``'s scores."""
    if name.startswith("nearest"):
        return ()
    if name.startswith("dwell"):
        return (params.sigma_mm,)
    return (params.sigma_mm, params.gap_fill)


@dataclass(frozen=True)
class Selection:
    """Per model, the parameters chosen and the inner accuracy of each candidate (label -> accuracy)."""

    params: dict[str, FeatureParams]
    inner_accuracy: dict[str, dict[str, float]]

    def report(self) -> dict[str, Any]:
        return {
            name: {
                "sigma_mm": p.sigma_mm,
                "gap_fill": p.gap_fill,
                "inner_accuracy": self.inner_accuracy[name],
            }
            for name, p in self.params.items()
        }


def label(params: FeatureParams) -> str:
    return f"{params.sigma_mm:g} mm, {params.gap_fill}"


def select_features(
    rows: RowSet,
    train_eps: NDArray[np.int64],
    participants: NDArray[np.str_],
    protocol: str,
    models: tuple[str, ...],
    grid: tuple[FeatureParams, ...],
    seed: int = 0,
) -> Selection:
    """Each model's parameters from ``grid``, by the inner cross-validation over ``train_eps``
    (``participants``: each episode's participant, for the ``participant`` protocol)."""
    inner = list(splits(protocol, participants[train_eps].tolist(), INNER_FOLDS, seed))
    folds = [(rows.trainable(rows.rows_of(train_eps[tr])), rows.rows_of(train_eps[va])) for tr, va in inner]
    chosen: dict[str, FeatureParams] = {}
    accuracy: dict[str, dict[str, float]] = {}
    for name in models:
        distinct: dict[tuple[Any, ...], FeatureParams] = {}
        for p in grid:
            distinct.setdefault(depends_on(name, p), p)
        candidates = list(distinct.values())
        if len(candidates) == 1:
            chosen[name], accuracy[name] = candidates[0], {}
            continue
        acc = {label(p): _inner_accuracy(rows, folds, name, rows.action, p, seed) for p in candidates}
        best = max(candidates, key=lambda p: acc[label(p)])  # max keeps the first of equals
        chosen[name], accuracy[name] = best, {k: round(v, 6) for k, v in acc.items()}
    return Selection(chosen, accuracy)


def _inner_accuracy(
    rows: RowSet,
    folds: list[tuple[NDArray[np.int64], NDArray[np.int64]]],
    name: str,
    action: Action,
    params: FeatureParams,
    seed: int,
) -> float:
    hits = total = 0
    for fit_rows, val_rows in folds:
        with single_openmp():
            model = fit_model(
                name, action, params, rows.X(0, fit_rows), rows.y[fit_rows], rows.episode[fit_rows], seed
            )
            s = scores(model, rows.X(0, val_rows), rows.episode[val_rows])
        correct = EpisodeGrid.of(rows.episode[val_rows], rows.y[val_rows], seed).correct(s)
        hits += int(correct.sum())
        total += len(correct)
    return hits / max(total, 1)
