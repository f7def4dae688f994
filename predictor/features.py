"""The paper's features as scikit-learn transformers, shared by offline evaluation and the live predictor.

Rows: one row per candidate object of an episode, built by :mod:`predictor.rows`:

- a pick row is ``[d_self (W), d_partner_1 (W), ..., d_partner_K (W), n_partners, step_rank,
  type_rank]``: the gaze distance window of the stock piece and of each open pattern cell of its
  type (NaN-padded to ``K``), then its context;
- a place row is ``[d_self (W), matches_held_type, complete, step_rank, type_rank]``.

The ranks are the task's order of steps (:class:`~predictor.candidates.PickContext`), -1 for a task
without one. The paper's models never see them; the joint model does.

``W`` = ``round(window_s * rate_hz)`` samples ending at the newest sample; distances in mm, NaN in
gaps. The transformers turn distances into the visual attention profile (VAP)
``P = exp(-d² / 2σ²)`` after filling gaps inside the window (``gap_fill``, see
:mod:`predictor.series`). Output, as in the paper:

- pick: ``[VAP of the piece (W), VAP of its matching open cell with the most attention (W)]``;
- place: ``[VAP of the cell (W), matches, complete]``.

With ``context`` (:class:`PickProfile`) or ``order`` (:class:`PlaceProfile`) the transformers
append the row's other context columns, for the joint model.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin

from predictor.series import GAP_FILLERS, FloatArray, vap

#: Context columns at the end of a row (see above).
PICK_EXTRA = 3
PLACE_EXTRA = 4
#: Of those, the columns the paper's place models see: matches, complete.
PLACE_PAPER = 2


class _WindowTransformer(TransformerMixin, BaseEstimator):
    """Common parameters: σ (mm), window length (s), sample rate (Hz), gap filling."""

    def __init__(
        self, sigma_mm: float = 60.0, window_s: float = 4.0, rate_hz: float = 75.0, gap_fill: str = "hold"
    ) -> None:
        self.sigma_mm = sigma_mm
        self.window_s = window_s
        self.rate_hz = rate_hz
        self.gap_fill = gap_fill

    @property
    def window(self) -> int:
        return round(self.window_s * self.rate_hz)

    def fit(self, X: Any, y: Any = None) -> _WindowTransformer:
        if self.gap_fill not in GAP_FILLERS:
            raise ValueError(f"gap_fill {self.gap_fill!r}, expected one of {sorted(GAP_FILLERS)}")
        if not self.sigma_mm > 0:
            raise ValueError(f"sigma_mm {self.sigma_mm!r}, expected > 0")
        self.n_features_in_ = np.asarray(X).shape[1]
        return self

    def profile(self, d_mm: FloatArray) -> FloatArray:
        """The VAP of distance windows (..., W) after gap filling, in float32 (ample for values in
        [0, 1]; half the memory traffic of float64, and the vectorised float32 exp)."""
        d32 = np.asarray(d_mm, dtype=np.float32)
        return vap(GAP_FILLERS[self.gap_fill](d32), np.float32(self.sigma_mm))


def split_pick(X: FloatArray, window: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Pick rows into (self (n, W), partners (n, K, W), context (n, PICK_EXTRA): n_partners, step_rank,
    type_rank)."""
    n, width = X.shape
    k, rest = divmod(width - PICK_EXTRA, window)
    if rest or k < 1:
        raise ValueError(f"pick rows of width {width}, expected (1 + K) * {window} + {PICK_EXTRA}")
    return X[:, :window], X[:, window : k * window].reshape(n, k - 1, window), X[:, k * window :]


def split_place(X: FloatArray, window: int) -> tuple[FloatArray, FloatArray]:
    """Place rows into (self (n, W), context (n, PLACE_EXTRA): matches, complete, step_rank, type_rank)."""
    if X.shape[1] != window + PLACE_EXTRA:
        raise ValueError(f"place rows of width {X.shape[1]}, expected {window} + {PLACE_EXTRA}")
    return X[:, :window], X[:, window:]


def best_partner(partners_vap: FloatArray) -> FloatArray:
    """Per row, the partner profile with the most attention (largest sum) in the window; zeros if none."""
    if partners_vap.shape[1] == 0:
        return np.zeros((partners_vap.shape[0], partners_vap.shape[2]))
    best = partners_vap.sum(axis=2).argmax(axis=1)
    return partners_vap[np.arange(len(best)), best]


class PickProfile(_WindowTransformer):
    """Pick rows to ``[VAP piece, VAP best matching open cell]`` (2 W features, the paper's);
    ``context``: and the row's context columns after them (2 W + PICK_EXTRA, for the joint model)."""

    def __init__(
        self,
        sigma_mm: float = 60.0,
        window_s: float = 4.0,
        rate_hz: float = 75.0,
        gap_fill: str = "hold",
        context: bool = False,
    ) -> None:
        super().__init__(sigma_mm, window_s, rate_hz, gap_fill)
        self.context = context

    def transform(self, X: Any) -> FloatArray:
        own, partners, ctx = split_pick(np.asarray(X, dtype=np.float32), self.window)
        out = [self.profile(own), best_partner(self.profile(partners))]
        return np.hstack([*out, ctx] if self.context else out)


class PlaceProfile(_WindowTransformer):
    """Place rows to ``[VAP cell, matches, complete]`` (W + 2 features, the paper's); ``order``: with
    the task's step ranks after them (W + PLACE_EXTRA, for the joint model)."""

    def __init__(
        self,
        sigma_mm: float = 60.0,
        window_s: float = 4.0,
        rate_hz: float = 75.0,
        gap_fill: str = "hold",
        order: bool = False,
    ) -> None:
        super().__init__(sigma_mm, window_s, rate_hz, gap_fill)
        self.order = order

    def transform(self, X: Any) -> FloatArray:
        own, ctx = split_place(np.asarray(X, dtype=np.float32), self.window)
        return np.hstack([self.profile(own), ctx if self.order else ctx[:, :PLACE_PAPER]])
