"""Summary features of attention profiles, for the gradient-boosting model (ours, not the paper's).

Per profile (W samples, newest last): mean attention over the whole window, over the last 0.5 s and
1 s, exponentially recency-weighted attention (time constants 0.25 s and 1 s), the attention at the
newest sample, the fraction of samples with P > 0.5 ("on the object"), and the time since P was last
above 0.5.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from predictor.features import _WindowTransformer, best_partner, split_pick, split_place
from predictor.series import FloatArray

N_SUMMARY = 8


def summarise(p: FloatArray, rate_hz: float) -> FloatArray:
    """Summary features (n, 8) of profiles ``p`` (n, W)."""
    w = p.shape[1]
    age_s = (w - 1 - np.arange(w)) / rate_hz
    recent = [p[:, age_s < s].mean(axis=1) for s in (0.5, 1.0)]
    decays = [np.exp(-age_s / tau) for tau in (0.25, 1.0)]
    weighted = [p @ (k / k.sum()) for k in decays]
    on = p > 0.5
    any_on = on.any(axis=1)
    last_on = w - 1 - np.argmax(on[:, ::-1], axis=1)
    since_s = np.where(any_on, (w - 1 - last_on) / rate_hz, w / rate_hz)
    cols = [p.mean(axis=1), *recent, *weighted, p[:, -1], on.mean(axis=1), since_s]
    return np.stack(cols, axis=1)


class PickSummary(_WindowTransformer):
    """Pick rows to summaries of the piece's and the best matching cell's profiles, and the partner count."""

    def transform(self, X: Any) -> FloatArray:
        own, partners, n_partners = split_pick(np.asarray(X, dtype=np.float32), self.window)
        p_own = self.profile(own)
        p_best = best_partner(self.profile(partners))
        return np.hstack(
            [summarise(p_own, self.rate_hz), summarise(p_best, self.rate_hz), n_partners[:, None]]
        )


class PlaceSummary(_WindowTransformer):
    """Place rows to summaries of the cell's profile, and matches / complete."""

    def transform(self, X: Any) -> FloatArray:
        own, ctx = split_place(np.asarray(X, dtype=np.float32), self.window)
        return np.hstack([summarise(self.profile(own), self.rate_hz), ctx])
