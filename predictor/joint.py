"""Scoring an episode's candidates jointly: a conditional logit over candidate-relative features.

The SVM and the boosting model score each candidate alone and the episode takes the argmax. Here
the candidates of one episode compete inside the model:

- Each candidate gets base features from its attention profile (:func:`base_features`): the eight
  summaries of :mod:`predictor.summary` (mean, recent and recency-weighted attention, the newest
  sample, time on and since the object), the number of visits (entries into P > 0.5) and the
  longest visit; for a pick, the same of its best matching open cell (the paper's A2 link); and
  the task's context: for a pick whether a matching cell is open and how many, for a place whether
  the cell matches the held piece and whether it is complete; for a task with an order of steps
  (GAIPAT's instructions), how many open steps come before the candidate's (its block, its type,
  its destination; :func:`order_features`), read like attention, relative to the others.
- Each attention feature is then read relative to the episode's other candidates
  (:func:`relative_features`): its share of the episode's total, whether it leads, its margin over
  the best other candidate, and its rank; once among all candidates and once among those that can
  be chosen (a stock piece with an open matching cell, an open cell of the held piece's type; zero
  for the others). A group-constant shift cancels in the softmax, so these
  carry what "x alone" cannot: attention is only high or low compared with the alternatives.
- The utility is linear in those features; P(candidate i chosen) is the softmax of the utilities
  over the episode (McFadden's conditional logit), fitted by L-BFGS on the episodes' log likelihood
  with an L2 penalty, on standardised features.

The probabilities of an episode sum to one, by construction, and every feature is a symmetric
function of the other candidates, so the scores do not depend on the order of the candidates.

``groups`` (each row's episode) goes with ``fit`` and ``predict_proba``; without it all rows are
one episode, which is what the live predictor scores at each gaze sample.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize
from sklearn.base import BaseEstimator, ClassifierMixin

from predictor.features import PICK_EXTRA, PLACE_EXTRA
from predictor.series import FloatArray
from predictor.summary import summarise

#: Columns :func:`relative_features` makes of each attention feature.
N_RELATIVE = 5


def visits(p: FloatArray, rate_hz: float) -> FloatArray:
    """Per profile (n, W): entries into P > 0.5 per second of window, and the longest run (s).

    A run is found by its two edges in the row padded with "off" on both sides, all rows at once;
    an entry is a run (one that opens the window counts)."""
    n, w = p.shape
    if w == 0 or n == 0:
        return np.zeros((n, 2))
    padded = np.zeros((n, w + 2), dtype=np.int8)
    padded[:, 1:-1] = p > 0.5
    edge = np.diff(padded, axis=1).ravel()  # +1 where a run starts, -1 just after it ends
    starts, ends = np.flatnonzero(edge == 1), np.flatnonzero(edge == -1)
    row = starts // (w + 1)
    entries = np.bincount(row, minlength=n)
    longest = np.zeros(n)
    if len(starts):
        first = np.flatnonzero(np.r_[True, row[1:] != row[:-1]])
        longest[row[first]] = np.maximum.reduceat(ends - starts, first)
    return np.column_stack([entries * rate_hz / w, longest / rate_hz])


def order_features(ranks: FloatArray) -> FloatArray:
    """Per rank column (a task step rank, :class:`~predictor.candidates.PickContext`): 1 / (1 + rank),
    1 for the next step's candidate; 0 for a task without an order (rank -1). Read as attention is
    (relative to the other candidates: whether it leads, by how much, its rank)."""
    return np.where(ranks >= 0, 1.0 / (1.0 + np.maximum(ranks, 0)), 0.0)


def base_features(X: FloatArray, action: str, window: int, rate_hz: float) -> tuple[FloatArray, FloatArray]:
    """(attention features (n, A), context features (n, C)) of the profile rows ``X``: a pick row is
    ``[VAP piece, VAP best cell, n_partners, step_rank, type_rank]``, a place row ``[VAP cell,
    matches, complete, step_rank, type_rank]`` (rows without the ranks are read as a task without
    an order). The attention features end with the task order's (:func:`order_features`). The last
    context column is whether the candidate can be chosen (:func:`predictor.models.valid_candidates`)."""
    X = np.asarray(X, dtype=np.float32)
    own = X[:, :window]
    parts = [summarise(own, rate_hz), visits(own, rate_hz)]
    if action == "pick":
        cell = X[:, window : 2 * window]
        parts += [summarise(cell, rate_hz), visits(cell, rate_hz)]
        extra = X[:, 2 * window :].astype(np.float64)
        n_partners, ranks = extra[:, 0], _ranks_of(extra[:, 1:], PICK_EXTRA - 1)
        context = np.column_stack([np.log1p(n_partners), n_partners > 0])
    else:
        extra = X[:, window:].astype(np.float64)
        matches, complete, ranks = extra[:, 0], extra[:, 1], _ranks_of(extra[:, 2:], PLACE_EXTRA - 2)
        context = np.column_stack([matches, complete, (matches > 0) & (complete == 0)])
    parts.append(order_features(ranks))
    return np.hstack(parts).astype(np.float64), context.astype(np.float64)


def _ranks_of(columns: FloatArray, n: int) -> FloatArray:
    """The ``n`` rank columns of a row's context, -1 (no order) where the rows carry none."""
    return columns if columns.shape[1] == n else np.full((len(columns), n), -1.0)


class Groups:
    """Rows grouped by episode: ``inverse`` (each row's group 0..G-1), ``pos`` (its place in the
    group), ``size`` (G,)."""

    def __init__(self, groups: Any, n: int) -> None:
        if groups is None:  # one episode: what the live predictor scores at each gaze sample
            self.inverse = np.zeros(n, dtype=np.int64)
            self.size = np.array([n], dtype=np.int64)
            self.pos = np.arange(n, dtype=np.int64)
            return
        g = np.asarray(groups)
        if g.shape != (n,):
            raise ValueError(f"groups of shape {g.shape}, expected ({n},)")
        _, self.inverse = np.unique(g, return_inverse=True)
        self.inverse = self.inverse.astype(np.int64)
        self.size = np.bincount(self.inverse)
        order = np.argsort(self.inverse, kind="stable")
        starts = np.r_[0, np.cumsum(self.size)[:-1]]
        self.pos = np.empty(n, dtype=np.int64)
        self.pos[order] = np.arange(n) - starts[self.inverse[order]]

    @property
    def n_groups(self) -> int:
        return len(self.size)

    def softmax(self, u: FloatArray) -> FloatArray:
        """Each row's softmax over its group."""
        top = np.full(self.n_groups, -np.inf)
        np.maximum.at(top, self.inverse, u)
        e = np.exp(u - top[self.inverse])
        return np.asarray(e / np.bincount(self.inverse, weights=e, minlength=self.n_groups)[self.inverse])


def relative_features(a: FloatArray, groups: Groups) -> FloatArray:
    """Per attention column of ``a`` (n, A), relative to the row's episode: share of the episode's
    total (1 / size when the total is 0), leads (1 for each of tied leaders), margin over the best
    other candidate (0 alone), rank (0 lowest .. 1 highest, ties halved; 0.5 alone). Symmetric in
    the other candidates, so independent of their order. Output (n, 5 A), the five per column in
    that order, every column at once (the live predictor calls this at each gaze sample)."""
    a = np.asarray(a, dtype=np.float64)
    n, n_cols = a.shape
    if groups.n_groups == 1 and n <= ONE_EPISODE_MAX:
        return _relative_one(a)
    inv = groups.inverse
    width = int(groups.size.max(initial=1))
    n_g = groups.size[inv][:, None]
    occupied = np.arange(width)[None, :] < groups.size[:, None]
    pad = np.full((groups.n_groups, width, n_cols), -np.inf)
    pad[inv, groups.pos] = a
    total = np.where(occupied[..., None], pad, 0.0).sum(axis=1)[inv]
    share = np.where(total > 0, a / np.where(total > 0, total, 1.0), 1.0 / n_g)
    if width > 1:
        top = -np.partition(-pad, 1, axis=1)[:, :2]
        first_g, second_g = top[:, 0], top[:, 1]
    else:
        first_g, second_g = pad[:, 0], np.full_like(pad[:, 0], -np.inf)
    first, second = first_g[inv], second_g[inv]
    leads = a >= first
    n_top = (pad == first_g[:, None, :]).sum(axis=1)[inv]
    best_other = np.where(leads & (n_top == 1), second, first)
    margin = np.where(n_g > 1, a - np.where(np.isfinite(best_other), best_other, a), 0.0)
    below, ties = _ranks(pad, width - groups.size)
    below, ties = below[inv, :, groups.pos], ties[inv, :, groups.pos]
    rank = np.where(n_g > 1, (below + 0.5 * ties) / np.maximum(n_g - 1, 1), 0.5)
    return np.stack([a, share, leads, margin, rank], axis=2).reshape(n, -1)


#: Up to this many rows, one episode's relative features compare every pair of rows at once
#: (:func:`_relative_one`): the live predictor's call at each gaze sample.
ONE_EPISODE_MAX = 64


def _relative_one(a: FloatArray) -> FloatArray:
    """:func:`relative_features` of rows that are all one episode, from pairwise comparisons (n² per
    column: cheaper than sorting for the 4-24 candidates of a live call)."""
    n = len(a)
    total = a.sum(axis=0)
    share = np.where(total > 0, a / np.where(total > 0, total, 1.0), 1.0 / n)
    first = a.max(axis=0)
    leads = a >= first
    if n > 1:
        second = -np.partition(-a, 1, axis=0)[1]
        n_top = (a == first).sum(axis=0)
        best_other = np.where(leads & (n_top == 1), second, first)
        margin = a - best_other
        below = (a[:, None, :] > a[None, :, :]).sum(axis=1)
        ties = (a[:, None, :] == a[None, :, :]).sum(axis=1) - 1
        rank = (below + 0.5 * ties) / (n - 1)
    else:
        margin, rank = np.zeros_like(a), np.full_like(a, 0.5)
    return np.stack([a, share, leads, margin, rank], axis=2).reshape(n, -1)


def _ranks(pad: FloatArray, n_pad: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """For each value of ``pad`` (groups, width, columns; each group's ``n_pad`` unused places
    -inf, the values finite): how many of its group's values in that column are below it, and how
    many others equal it. Output (groups, columns, width). One sort per group and column: a value's
    equals are a run of the sorted values, the run's first place counts what is below."""
    values = np.ascontiguousarray(pad.transpose(0, 2, 1))
    order = np.argsort(values, axis=-1, kind="stable")
    s = np.take_along_axis(values, order, axis=-1)
    width = s.shape[-1]
    idx = np.arange(width)
    differs = s[..., 1:] != s[..., :-1]
    opens = np.concatenate([np.ones((*s.shape[:-1], 1), dtype=bool), differs], axis=-1)
    closes = np.concatenate([differs, np.ones((*s.shape[:-1], 1), dtype=bool)], axis=-1)
    first = np.maximum.accumulate(np.where(opens, idx, 0), axis=-1)
    last = np.flip(np.minimum.accumulate(np.flip(np.where(closes, idx, width), axis=-1), axis=-1), axis=-1)
    below, ties = np.empty_like(order), np.empty_like(order)
    np.put_along_axis(below, order, first - n_pad[:, None, None], axis=-1)
    np.put_along_axis(ties, order, last - first, axis=-1)
    return below, ties


class JointLogit(ClassifierMixin, BaseEstimator):
    """The conditional logit over an episode's candidates (module docstring). Input: the profile
    rows of :class:`~predictor.features.PickProfile` (``context=True``) or
    :class:`~predictor.features.PlaceProfile`. ``alpha``: the L2 penalty per episode on the
    standardised weights; None: chosen from :data:`ALPHAS` inside ``fit`` (``alpha_``)."""

    def __init__(
        self,
        action: str = "place",
        window_s: float = 4.0,
        rate_hz: float = 75.0,
        alpha: float | None = None,
        max_iter: int = 300,
        valid_only: bool = True,
    ) -> None:
        self.action = action
        self.window_s = window_s
        self.rate_hz = rate_hz
        self.alpha = alpha
        self.max_iter = max_iter
        self.valid_only = valid_only

    def _design(self, X: Any, groups: Groups) -> tuple[FloatArray, NDArray[np.bool_]]:
        """(features, competing rows): with ``valid_only`` only the candidates that can be chosen
        compete, in an episode that has any (as the ``*_valid`` baselines); every row otherwise."""
        window = round(self.window_s * self.rate_hz)
        attention, context = base_features(np.asarray(X), self.action, window, self.rate_hz)
        valid = context[:, -1] > 0
        among_valid = np.zeros((len(attention), attention.shape[1] * N_RELATIVE))
        if valid.any():
            n_valid = int(valid.sum())  # one episode (a live call) needs no grouping
            subset = Groups(None if groups.n_groups == 1 else groups.inverse[valid], n_valid)
            among_valid[valid] = relative_features(attention[valid], subset)
        Z = np.hstack([relative_features(attention, groups), among_valid, context])
        if not self.valid_only:
            return Z, np.ones(len(Z), dtype=bool)
        any_valid = np.bincount(groups.inverse, weights=valid.astype(np.float64), minlength=groups.n_groups)
        return Z, np.asarray(valid | (any_valid == 0)[groups.inverse])

    def fit(self, X: Any, y: Any, groups: Any = None) -> JointLogit:
        if self.action not in ("pick", "place"):
            raise ValueError(f"action {self.action!r}, expected 'pick' or 'place'")
        X = np.asarray(X)
        y = np.asarray(y).astype(np.int64)
        self.classes_ = np.unique(y)
        self.n_features_in_ = X.shape[1]
        g = Groups(groups, len(y))
        Z, competing = self._design(X, g)
        self.mean_ = Z.mean(axis=0)
        scale = Z.std(axis=0)
        self.scale_ = np.where(scale > 1e-12, scale, 1.0)
        problem = _Problem.of((Z - self.mean_) / self.scale_, y == 1, competing, g.inverse)
        if self.alpha is not None:
            self.alpha_ = float(self.alpha)
        else:
            self.alpha_, self.inner_nll_ = problem.select(ALPHAS, self.max_iter)
        self.coef_, self.n_iter_ = problem.solve(self.alpha_, self.max_iter)
        return self

    def utility(self, X: Any, groups: Any = None) -> FloatArray:
        """Each row's utility; -inf for a row that does not compete."""
        X = np.asarray(X)
        return self._utility(X, Groups(groups, len(X)))

    def _utility(self, X: FloatArray, g: Groups) -> FloatArray:
        Z, competing = self._design(X, g)
        w = self.coef_ / self.scale_  # the standardisation folded into the weights: one pass over Z
        return np.where(competing, Z @ w - self.mean_ @ w, -np.inf)

    def predict_proba(self, X: Any, groups: Any = None) -> FloatArray:
        """(n, 2): [1 - P, P], P the candidate's softmax probability over its episode."""
        X = np.asarray(X)
        g = Groups(groups, len(X))
        p = g.softmax(self._utility(X, g))
        return np.column_stack([1.0 - p, p])

    def predict(self, X: Any, groups: Any = None) -> NDArray[np.int64]:
        """1 for each episode's most probable candidates, 0 elsewhere."""
        X = np.asarray(X)
        g = Groups(groups, len(X))
        p = g.softmax(self._utility(X, g))
        best = np.full(g.n_groups, -np.inf)
        np.maximum.at(best, g.inverse, p)
        return (p >= best[g.inverse]).astype(np.int64)


#: The L2 penalties ``alpha=None`` chooses from, by an inner cross-validation over the training
#: episodes (:data:`INNER_FOLDS` folds; held-out accuracy, then log likelihood): nested, never on
#: scored episodes.
ALPHAS = (1e-3, 1e-2, 1e-1, 1.0)
INNER_FOLDS = 3


@dataclass(frozen=True)
class _Problem:
    """The training episodes as a likelihood: standardised rows ``Z`` of the episodes that have a
    choice, each row's episode ``episode`` (0..E-1) and ``weight`` (1 on the chosen row)."""

    Z: FloatArray
    weight: FloatArray
    episode: NDArray[np.int64]

    @classmethod
    def of(
        cls,
        Z: FloatArray,
        chosen: NDArray[np.bool_],
        competing: NDArray[np.bool_],
        episode: NDArray[np.int64],
    ) -> _Problem:
        """An episode whose choice is not among its competing rows is learned over all its rows;
        one without a chosen row says nothing here."""
        c = chosen.astype(np.float64)
        n = int(episode.max(initial=-1)) + 1
        chosen_competes = np.bincount(episode, weights=c * competing, minlength=n) > 0
        has_choice = np.bincount(episode, weights=c, minlength=n) > 0
        keep = has_choice[episode] & (competing | ~chosen_competes[episode])
        return cls(Z[keep], c[keep], Groups(episode[keep], int(keep.sum())).inverse)

    def subset(self, episodes: NDArray[np.bool_]) -> _Problem:
        rows = episodes[self.episode]
        return _Problem(self.Z[rows], self.weight[rows], Groups(self.episode[rows], int(rows.sum())).inverse)

    def nll(self, w: FloatArray) -> float:
        """Mean negative log likelihood per episode."""
        g = Groups(self.episode, len(self.episode))
        p = g.softmax(self.Z @ w)
        return float(-(self.weight * np.log(np.clip(p, 1e-300, None))).sum() / max(g.n_groups, 1))

    def solve(self, alpha: float, max_iter: int) -> tuple[FloatArray, int]:
        """The weights minimising the episodes' mean NLL + alpha/2 |w|², and L-BFGS's iterations."""
        g = Groups(self.episode, len(self.episode))
        n_eps = max(g.n_groups, 1)
        weight = self.weight / np.bincount(g.inverse, weights=self.weight)[g.inverse].clip(1.0)
        total = _episode_weight(weight, g)
        Z = self.Z

        def loss(w: FloatArray) -> tuple[float, FloatArray]:
            p = g.softmax(Z @ w)
            nll = -(weight * np.log(np.clip(p, 1e-300, None))).sum() / n_eps
            grad = Z.T @ ((p * total - weight) / n_eps)
            return float(nll + 0.5 * alpha * w @ w), np.asarray(grad + alpha * w)

        w = np.zeros(Z.shape[1])
        if not weight.any():
            return w, 0
        res = minimize(loss, w, jac=True, method="L-BFGS-B", options={"maxiter": max_iter})
        return np.asarray(res.x), int(res.nit)

    def accuracy(self, w: FloatArray) -> float:
        """Share of episodes whose chosen row has the highest utility (ties count as misses)."""
        g = Groups(self.episode, len(self.episode))
        u = self.Z @ w
        best = np.full(g.n_groups, -np.inf)
        np.maximum.at(best, g.inverse, u)
        top = np.bincount(g.inverse, weights=(u >= best[g.inverse]).astype(np.float64), minlength=g.n_groups)
        hit = np.bincount(g.inverse, weights=self.weight * (u >= best[g.inverse]), minlength=g.n_groups)
        return float(((hit > 0) & (top == 1)).mean()) if g.n_groups else 0.0

    def select(self, alphas: tuple[float, ...], max_iter: int) -> tuple[float, dict[str, list[float]]]:
        """The alpha of the best held-out accuracy over :data:`INNER_FOLDS` folds of episodes, then
        the lowest held-out NLL, then the larger penalty; and each alpha's (accuracy, NLL)."""
        n = int(self.episode.max(initial=-1)) + 1
        fold = np.random.default_rng(0).permutation(n) % INNER_FOLDS
        scores: dict[str, list[float]] = {}
        for alpha in alphas:
            acc, nll = [], []
            for k in range(INNER_FOLDS):
                if not (fold != k).any() or not (fold == k).any():
                    continue
                w, _ = self.subset(fold != k).solve(alpha, max_iter)
                held_out = self.subset(fold == k)
                acc.append(held_out.accuracy(w))
                nll.append(held_out.nll(w))
            scores[f"{alpha:g}"] = [float(np.mean(acc)) if acc else 0.0, float(np.mean(nll)) if nll else 0.0]
        best = max(reversed(alphas), key=lambda a: (scores[f"{a:g}"][0], -scores[f"{a:g}"][1]))
        return best, scores


def _episode_weight(weight: FloatArray, groups: Groups) -> FloatArray:
    """Each row's episode's total weight of chosen rows (1 with one chosen candidate)."""
    return np.asarray(np.bincount(groups.inverse, weights=weight, minlength=groups.n_groups)[groups.inverse])
