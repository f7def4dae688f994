"""Summary features of attention profiles, for the gradient-boosting model (ours, not the paper's).

Input: the output of :class:`~predictor.features.PickProfile` (``[VAP piece, VAP best cell]``) or
:class:`~predictor.features.PlaceProfile` (``[VAP cell, matches, complete]``), so the boosting
pipeline shares its first step with the SVM's and the evaluation computes the profiles once.

Per profile (W samples, newest last): mean attention over the whole window, over the last 0.5 s and
1 s, exponentially recency-weighted attention (time constants 0.25 s and 1 s), the attention at the
newest sample, the fraction of samples with P > 0.5 ("on the object"), and the time since P was last
above 0.5.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin

from predictor.series import FloatArray

N_SUMMARY = 8


@lru_cache(maxsize=16)
def _mean_weights(w: int, rate_hz: float, dtype: str) -> FloatArray:
    """(W, 5) the weights of the five means, each column summing to 1 (read-only: it is shared)."""
    age_s = (w - 1 - np.arange(w)) / rate_hz
    weights = [np.ones(w)] + [(age_s < s).astype(np.float64) for s in (0.5, 1.0)]
    weights += [np.exp(-age_s / tau) for tau in (0.25, 1.0)]
    out = np.stack([k / k.sum() for k in weights], axis=1).astype(dtype)
    out.flags.writeable = False
    return out


def summarise(p: FloatArray, rate_hz: float) -> FloatArray:
    """Summary features (n, 8) of profiles ``p`` (n, W). The five weighted means (whole window, last
    0.5 s and 1 s, the two recency weightings) are one matrix product: one pass over ``p``."""
    n, w = p.shape
    means = p @ _mean_weights(w, float(rate_hz), p.dtype.str)
    on = p > 0.5
    last_on = w - 1 - np.argmax(on[:, ::-1], axis=1)
    any_on = on[np.arange(n), last_on]  # argmax finds an "on" sample if there is one
    since_s = np.where(any_on, (w - 1 - last_on) / rate_hz, w / rate_hz)
    return np.column_stack([means, p[:, -1], np.count_nonzero(on, axis=1) / w, since_s])


class ProfileSummary(TransformerMixin, BaseEstimator):
    """Profiles to summaries: pick ``[summary piece, summary best cell]`` (16), place
    ``[summary cell, matches, complete]`` (10)."""

    def __init__(self, action: str = "place", window_s: float = 4.0, rate_hz: float = 75.0) -> None:
        self.action = action
        self.window_s = window_s
        self.rate_hz = rate_hz

    def fit(self, X: Any, y: Any = None) -> ProfileSummary:
        if self.action not in ("pick", "place"):
            raise ValueError(f"action {self.action!r}, expected 'pick' or 'place'")
        self.n_features_in_ = np.asarray(X).shape[1]
        return self

    def transform(self, X: Any) -> FloatArray:
        X = np.asarray(X)
        w = round(self.window_s * self.rate_hz)
        own = summarise(X[:, :w], self.rate_hz)
        if self.action == "pick":
            return np.hstack([own, summarise(X[:, w : 2 * w], self.rate_hz)])
        return np.hstack([own, X[:, w:]])
