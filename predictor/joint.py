"""Scoring an episode's candidates jointly: a conditional logit over candidate-relative features.

The SVM and the boosting model score each candidate alone and the episode takes the argmax. Here
the candidates of one episode compete inside the model:

- Each candidate gets base features from its attention profile (:func:`base_features`): the eight
  summaries of :mod:`predictor.summary` (mean, recent and recency-weighted attention, the newest
  sample, time on and since the object), the number of visits (entries into P > 0.5) and the
  longest visit; for a pick, the same of its best matching open cell (the paper's A2 link); and
  the task's context: for a pick whether a matching cell is open and how many, for a place whether
  the cell matches the held piece and whether it is complete.
- Each attention feature is then read relative to the episode's other candidates
  (:func:`relative_features`): its share of the episode's total, whether it leads, its margin over
  the best other candidate, and its rank. A group-constant shift cancels in the softmax, so these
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

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize
from sklearn.base import BaseEstimator, ClassifierMixin

from predictor.features import PICK_EXTRA, PLACE_EXTRA
from predictor.series import FloatArray
from predictor.summary import summarise

#: Columns of :func:`base_features` per profile: the eight summaries, visits per second, longest visit (s).
N_PROFILE = 10


def visits(p: FloatArray, rate_hz: float) -> FloatArray:
    """Per profile (n, W): entries into P > 0.5 per second of window, and the longest run (s)."""
    on = p > 0.5
    n, w = on.shape
    entries = np.count_nonzero(on[:, 1:] & ~on[:, :-1], axis=1) + on[:, 0]
    # longest run of "on": positions since the last "off", maximised
    idx = np.arange(w)
    last_off = np.maximum.accumulate(np.where(on, -1, idx), axis=1)
    run = np.where(on, idx - last_off, 0).max(axis=1) if w else np.zeros(n)
    return np.column_stack([entries * rate_hz / max(w, 1), run / rate_hz])


def base_features(X: FloatArray, action: str, window: int, rate_hz: float) -> tuple[FloatArray, FloatArray]:
    """(attention features (n, A), context features (n, C)) of the profile rows ``X``: a pick row is
    ``[VAP piece, VAP best cell, n_partners]``, a place row ``[VAP cell, matches, complete]``."""
    X = np.asarray(X, dtype=np.float32)
    own = X[:, :window]
    parts = [summarise(own, rate_hz), visits(own, rate_hz)]
    if action == "pick":
        cell = X[:, window : 2 * window]
        parts += [summarise(cell, rate_hz), visits(cell, rate_hz)]
        n_partners = X[:, -PICK_EXTRA].astype(np.float64)
        context = np.column_stack([n_partners > 0, np.log1p(n_partners)])
    else:
        matches, complete = X[:, -PLACE_EXTRA].astype(np.float64), X[:, -1].astype(np.float64)
        context = np.column_stack([matches, complete, (matches > 0) & (complete == 0)])
    return np.hstack(parts).astype(np.float64), context.astype(np.float64)


class Groups:
    """Rows grouped by episode: ``inverse`` (each row's group 0..G-1), ``pos`` (its place in the
    group), ``size`` (G,)."""

    def __init__(self, groups: Any, n: int) -> None:
        g = np.zeros(n, dtype=np.int64) if groups is None else np.asarray(groups)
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

    def padded(self, x: FloatArray, fill: float) -> FloatArray:
        """(G, max size) matrix of ``x`` by group and position, ``fill`` where a group has no row."""
        out = np.full((self.n_groups, int(self.size.max(initial=1))), fill, dtype=np.float64)
        out[self.inverse, self.pos] = x
        return out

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
    the other candidates, so independent of their order."""
    inv, n_g = groups.inverse, groups.size[groups.inverse]
    occupied = np.arange(int(groups.size.max(initial=1)))[None, :] < groups.size[:, None]
    out = []
    for c in range(a.shape[1]):
        x = a[:, c]
        total = np.bincount(inv, weights=x, minlength=groups.n_groups)[inv]
        share = np.where(total > 0, x / np.where(total > 0, total, 1.0), 1.0 / n_g)
        pad = groups.padded(x, -np.inf)
        top2 = -np.sort(-pad, axis=1)[:, :2] if pad.shape[1] > 1 else np.c_[pad, np.full(len(pad), -np.inf)]
        first, second = top2[inv, 0], top2[inv, 1]
        leads = x >= first
        n_top = np.bincount(inv, weights=leads.astype(np.float64), minlength=groups.n_groups)[inv]
        best_other = np.where(leads & (n_top == 1), second, first)
        margin = np.where(n_g > 1, x - np.where(np.isfinite(best_other), best_other, x), 0.0)
        real = occupied[inv]
        below = ((pad[inv] < x[:, None]) & real).sum(axis=1)
        ties = ((pad[inv] == x[:, None]) & real).sum(axis=1) - 1
        rank = np.where(n_g > 1, (below + 0.5 * ties) / np.maximum(n_g - 1, 1), 0.5)
        out.append(np.column_stack([x, share, leads, margin, rank]))
    return np.hstack(out)


class JointLogit(ClassifierMixin, BaseEstimator):
    """The conditional logit over an episode's candidates (module docstring). Input: the profile
    rows of :class:`~predictor.features.PickProfile` (``context=True``) or
    :class:`~predictor.features.PlaceProfile`. ``alpha``: the L2 penalty per episode on the
    standardised weights."""

    def __init__(
        self,
        action: str = "place",
        window_s: float = 4.0,
        rate_hz: float = 75.0,
        alpha: float = 1e-3,
        max_iter: int = 300,
    ) -> None:
        self.action = action
        self.window_s = window_s
        self.rate_hz = rate_hz
        self.alpha = alpha
        self.max_iter = max_iter

    def _design(self, X: Any, groups: Groups) -> FloatArray:
        window = round(self.window_s * self.rate_hz)
        attention, context = base_features(np.asarray(X), self.action, window, self.rate_hz)
        return np.hstack([relative_features(attention, groups), context])

    def fit(self, X: Any, y: Any, groups: Any = None) -> JointLogit:
        if self.action not in ("pick", "place"):
            raise ValueError(f"action {self.action!r}, expected 'pick' or 'place'")
        X = np.asarray(X)
        y = np.asarray(y).astype(np.int64)
        self.classes_ = np.unique(y)
        self.n_features_in_ = X.shape[1]
        g = Groups(groups, len(y))
        Z = self._design(X, g)
        self.mean_ = Z.mean(axis=0)
        scale = Z.std(axis=0)
        self.scale_ = np.where(scale > 1e-12, scale, 1.0)
        Z = (Z - self.mean_) / self.scale_
        chosen = np.bincount(g.inverse, weights=(y == 1).astype(np.float64), minlength=g.n_groups)
        keep = (chosen > 0)[g.inverse]  # an episode without a chosen row says nothing here
        sub = Groups(g.inverse[keep], int(keep.sum()))
        Zk, yk = Z[keep], (y[keep] == 1).astype(np.float64)
        n_eps = max(sub.n_groups, 1)
        weight = yk / np.bincount(sub.inverse, weights=yk, minlength=sub.n_groups)[sub.inverse].clip(1.0)

        def loss(w: FloatArray) -> tuple[float, FloatArray]:
            u = Zk @ w
            p = sub.softmax(u)
            nll = -(weight * np.log(np.clip(p, 1e-300, None))).sum() / n_eps
            grad = Zk.T @ ((p * _episode_weight(weight, sub) - weight) / n_eps)
            return float(nll + 0.5 * self.alpha * w @ w), np.asarray(grad + self.alpha * w)

        w0 = np.zeros(Z.shape[1])
        if len(yk) and yk.any():
            res = minimize(loss, w0, jac=True, method="L-BFGS-B", options={"maxiter": self.max_iter})
            w0 = res.x
            self.n_iter_ = int(res.nit)
        else:
            self.n_iter_ = 0
        self.coef_ = np.asarray(w0)
        return self

    def utility(self, X: Any, groups: Any = None) -> FloatArray:
        X = np.asarray(X)
        g = Groups(groups, len(X))
        return np.asarray(((self._design(X, g) - self.mean_) / self.scale_) @ self.coef_)

    def predict_proba(self, X: Any, groups: Any = None) -> FloatArray:
        """(n, 2): [1 - P, P], P the candidate's softmax probability over its episode."""
        X = np.asarray(X)
        g = Groups(groups, len(X))
        p = g.softmax(((self._design(X, g) - self.mean_) / self.scale_) @ self.coef_)
        return np.column_stack([1.0 - p, p])

    def predict(self, X: Any, groups: Any = None) -> NDArray[np.int64]:
        """1 for each episode's most probable candidate (ties: the first), 0 elsewhere."""
        X = np.asarray(X)
        g = Groups(groups, len(X))
        p = self.predict_proba(X, groups)[:, 1]
        best = np.full(g.n_groups, -np.inf)
        np.maximum.at(best, g.inverse, p)
        return (p >= best[g.inverse]).astype(np.int64)


def _episode_weight(weight: FloatArray, groups: Groups) -> FloatArray:
    """Each row's episode's total weight of chosen rows (1 with one chosen candidate)."""
    return np.asarray(np.bincount(groups.inverse, weights=weight, minlength=groups.n_groups)[groups.inverse])
