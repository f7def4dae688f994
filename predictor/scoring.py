"""From candidate scores to episode predictions, fast enough for every shift of the sweep."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sklearn.pipeline import Pipeline

from predictor.fast import FastPipeline
from predictor.models import scores
from predictor.series import FloatArray

TIE_JITTER = 1e-9


@dataclass(frozen=True)
class EpisodeGrid:
    """The rows of a set of episodes as a padded (episodes, max candidates) index matrix."""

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
            [int(np.flatnonzero(y[s : s + c])[0]) for s, c in zip(starts, counts, strict=True)]
        )
        rng = np.random.default_rng(seed)
        return cls(index, label_pos, rng.random(index.shape) * TIE_JITTER)

    def predict(self, row_scores: FloatArray) -> NDArray[np.int64]:
        """The best-scoring candidate of each episode; exact ties are broken at random (seeded)."""
        s = np.where(np.isfinite(row_scores), row_scores, -1e30)
        padded = np.where(self.index >= 0, s[np.maximum(self.index, 0)], -np.inf)
        return np.argmax(padded + self.jitter, axis=1)

    def correct(self, row_scores: FloatArray) -> NDArray[np.bool_]:
        return self.predict(row_scores) == self.label_pos


def row_scores(model: Any, X: FloatArray, fast: FastPipeline | None = None) -> FloatArray:
    """Scores of rows ``X``; the fast path for the SVM when given."""
    return fast.proba(X) if fast is not None else scores(model, X)


class SharedFeatures:
    """Scores several pipelines on the same rows, computing each distinct first step once (the SVM
    and the boosting model share their profile transformer)."""

    def __init__(self, models: dict[str, Any], fast: dict[str, FastPipeline]) -> None:
        self.models = models
        self.fast = fast

    @staticmethod
    def _key(model: Any) -> tuple[str, tuple[tuple[str, Any], ...]] | None:
        if not isinstance(model, Pipeline):
            return None
        first = model.steps[0][1]
        return type(first).__qualname__, tuple(sorted(first.get_params().items()))

    def scores(self, X: FloatArray) -> dict[str, FloatArray]:
        cache: dict[Any, FloatArray] = {}
        out: dict[str, FloatArray] = {}
        for name, model in self.models.items():
            key = self._key(model)
            if key is None:
                out[name] = row_scores(model, X)
                continue
            if key not in cache:
                cache[key] = model.steps[0][1].transform(X)
            feats = cache[key]
            if name in self.fast:
                out[name] = self.fast[name].svm.proba(feats)
            else:
                out[name] = np.asarray(model[1:].predict_proba(feats))[:, 1]
        return out
