"""From candidate scores to episode predictions, fast enough for every shift of the sweep."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sklearn.pipeline import Pipeline

from predictor.fast import FastCalibratedSVC
from predictor.models import is_joint, scores
from predictor.rows import RowSet
from predictor.series import FloatArray
from predictor.sweep import BaselineSweep, ProfileSweep


@dataclass(frozen=True)
class EpisodeGrid:
    """The rows of a set of episodes as a padded (episodes, max candidates) index matrix.

    ``label_pos`` is the chosen candidate's position in its episode, -1 for an episode whose chosen
    object is not among its candidates (:attr:`predictor.dataset.Episode.label` -1): it counts as
    a miss for every model."""

    index: NDArray[np.int64]
    label_pos: NDArray[np.int64]
    jitter: FloatArray

    @classmethod
    def of(cls, row_episode: NDArray[np.int64], y: NDArray[np.int64], seed: int = 0) -> EpisodeGrid:
        """``row_episode``: each row's episode id, rows of one episode contiguous."""
        starts = np.flatnonzero(np.r_[True, row_episode[1:] != row_episode[:-1]])
        counts = np.diff(np.r_[starts, len(row_episode)])
        width = int(counts.max())
        offs = np.arange(width)
        index = np.where(offs[None, :] < counts[:, None], starts[:, None] + offs[None, :], -1)
        label_pos = np.array(
            [_chosen(y[s : s + c]) for s, c in zip(starts, counts, strict=True)], dtype=np.int64
        )
        rng = np.random.default_rng(seed)
        return cls(index, label_pos, rng.random(index.shape))

    def predict(self, row_scores: FloatArray) -> NDArray[np.int64]:
        """The best-scoring candidate of each episode. Exact ties are broken at random (seeded),
        whatever their value: candidates without a score (-inf, NaN: no valid gaze sample) tie
        with each other, below every finite score."""
        s = np.where(np.isnan(row_scores), -np.inf, row_scores)
        padded = np.where(self.index >= 0, s[np.maximum(self.index, 0)], -np.inf)
        best = padded.max(axis=1, keepdims=True)
        tied = (padded == best) & (self.index >= 0)
        return np.argmax(np.where(tied, self.jitter, -1.0), axis=1)

    def correct(self, row_scores: FloatArray) -> NDArray[np.bool_]:
        return self.predict(row_scores) == self.label_pos

    def confidence(self, row_probabilities: FloatArray) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Per episode, from the candidates' P(chosen): the predicted candidate's probability once
        the episode's probabilities are normalised to sum to 1 (uniform when they are all 0), and
        the multi-class Brier score ``sum_i (q_i - y_i)^2`` (y all 0 when the target is no
        candidate)."""
        p = np.clip(np.nan_to_num(row_probabilities, nan=0.0), 0.0, None)
        valid = self.index >= 0
        padded = np.where(valid, p[np.maximum(self.index, 0)], 0.0)
        total = padded.sum(axis=1, keepdims=True)
        n = valid.sum(axis=1, keepdims=True)
        q = np.where(total > 0, padded / np.where(total > 0, total, 1.0), valid / n)
        pred = self.predict(row_probabilities)
        conf = q[np.arange(len(q)), pred]
        onehot = np.zeros_like(q)
        hit = self.label_pos >= 0
        onehot[np.flatnonzero(hit), self.label_pos[hit]] = 1.0
        brier = (np.where(valid, q - onehot, 0.0) ** 2).sum(axis=1)
        return np.asarray(conf, dtype=np.float64), np.asarray(brier, dtype=np.float64)


def _chosen(y: NDArray[np.int64]) -> int:
    hit = np.flatnonzero(y)
    return int(hit[0]) if len(hit) else -1


def _features_key(model: Any) -> tuple[str, tuple[tuple[str, Any], ...]] | None:
    if not isinstance(model, Pipeline):
        return None
    first = model.steps[0][1]
    return type(first).__qualname__, tuple(sorted(first.get_params().items()))


class SweepScorer:
    """Scores several models on the test rows at any set of shifts. Pipelines sharing a first step
    (the SVM and the boosting model share their profile transformer) get its output computed once,
    from a :class:`~predictor.sweep.ProfileSweep` when the gap filling allows; the SVM runs on the
    fast path (:mod:`predictor.fast`), optionally on some rows only (the others score 0)."""

    def __init__(self, rows: RowSet, test_rows: NDArray[np.int64], models: dict[str, Any]) -> None:
        self.rows = rows
        self.test_rows = test_rows
        self.models = models
        self.fast = {n: FastCalibratedSVC.from_fitted(m[-1]) for n, m in models.items() if n == "svm"}
        self.sweeps: dict[Any, ProfileSweep | None] = {}
        self.baselines: dict[str, BaselineSweep] = {}
        shared: dict[Any, ProfileSweep] = {}  # profiles that differ only in their extra columns
        for name, model in models.items():
            key = _features_key(model)
            if key is not None and key not in self.sweeps:
                self.sweeps[key] = ProfileSweep.of(rows, test_rows, model.steps[0][1], shared)
            baseline = BaselineSweep.of(rows, test_rows, model) if key is None else None
            if baseline is not None:
                self.baselines[name] = baseline

    def groups(self, shifts: Sequence[int]) -> NDArray[np.int64]:
        """Each scored row's episode, distinct per shift (a joint model's candidates compete within one)."""
        episode = self.rows.episode[self.test_rows]
        span = int(episode.max(initial=0)) + 1
        return np.concatenate([episode + k * span for k in range(len(shifts))])

    def _raw(self, shifts: Sequence[int]) -> FloatArray:
        return np.vstack([self.rows.X(s, self.test_rows) for s in shifts])

    def _features(
        self, key: Any, model: Pipeline, shifts: Sequence[int], windows: dict[Any, list[Any]]
    ) -> FloatArray:
        """The features step's output at ``shifts``; ``windows``: the profile windows of this call
        by :meth:`~predictor.sweep.ProfileSweep.base_key`, shared by the sweeps that differ only
        in their extra columns (computed on first use)."""
        sweep = self.sweeps[key]
        if sweep is None:
            return np.asarray(model.steps[0][1].transform(self._raw(shifts)))
        base = sweep.base_key()
        if base not in windows:
            windows[base] = [sweep.windows_at(s) for s in shifts]
        return np.vstack([sweep.compose(w) for w in windows[base]])

    def scores(
        self,
        shifts: Sequence[int],
        svm_rows: NDArray[np.bool_] | None = None,
        names: Sequence[str] | None = None,
    ) -> dict[str, FloatArray]:
        """Per model (``names``, default all), the scores of the test rows at each shift
        (shift-major). ``svm_rows``: score the SVM on these test rows only, the others get P = 0."""
        cache: dict[Any, FloatArray] = {}
        windows: dict[Any, list[Any]] = {}
        raw: FloatArray | None = None
        out: dict[str, FloatArray] = {}
        for name in self.models if names is None else names:
            model = self.models[name]
            key = _features_key(model)
            if name in self.baselines:
                out[name] = np.concatenate([self.baselines[name].at(s) for s in shifts])
                continue
            if key is None:
                raw = self._raw(shifts) if raw is None else raw
                out[name] = scores(model, raw, self.groups(shifts))
                continue
            if key not in cache:
                cache[key] = self._features(key, model, shifts, windows)
            feats = cache[key]
            if name in self.fast:
                out[name] = self._svm(self.fast[name], feats, len(shifts), svm_rows)
            elif is_joint(model):
                out[name] = np.asarray(model[1:].predict_proba(feats, groups=self.groups(shifts)))[:, 1]
            else:
                out[name] = np.asarray(model[1:].predict_proba(feats))[:, 1]
        return out

    @staticmethod
    def _svm(
        fast: FastCalibratedSVC, feats: FloatArray, n_shifts: int, rows: NDArray[np.bool_] | None
    ) -> FloatArray:
        if rows is None:
            return fast.proba(feats)
        keep = np.tile(rows, n_shifts)
        out = np.zeros(len(feats))
        out[keep] = fast.proba(feats[keep])
        return out
