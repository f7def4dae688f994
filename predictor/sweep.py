"""The profile features of every shift of the t_prior sweep, from one pass over each row's segment.

For ``hold`` and ``zero`` gap filling, the window ending ``s`` samples before the action has the
same VAP as the slice of the gap-filled whole segment, except at a gap that opens the window: inside
the window nothing precedes it, so it is no attention, while the whole segment holds the value from
before. So the segment is filled and turned into VAP once, and each shift is a slice with the
samples before the first valid one of the window set to zero: bit for bit what
:class:`~predictor.features.PickProfile` / :class:`~predictor.features.PlaceProfile` compute from
the window (``tests/unit/predictor/test_predictor_sweep.py``). ``interpolate`` also depends on the
window's end, so it takes the transformer's own path.

:class:`BaselineSweep` does the same for the two baselines, from the candidate's own distances:
``dwell`` sums a slice of the segment's VAP, ``nearest`` reads the held distance at the window's
end when the window holds a valid sample.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from predictor.features import PLACE_PAPER, PickProfile, PlaceProfile
from predictor.models import Dwell, NearestGaze, NextStep, restrict
from predictor.rows import RowSet
from predictor.series import GAP_FILLERS, FloatArray, fill_hold, vap

#: Gap fillings whose window profile is a masked slice of the segment's profile.
SLICEABLE = ("hold", "zero")


@dataclass(frozen=True)
class ProfileSweep:
    """``profile`` (rows, channels, L) VAP of the filled segments; ``first_valid`` (rows, channels,
    L) the index of the first valid sample at or after each position (L if none; ``None`` for
    ``zero``, where a gap is no attention anyway); ``extra`` the context columns."""

    action: str
    profile: NDArray[np.float32]
    first_valid: NDArray[np.int32] | None
    extra: NDArray[np.float32]
    window: int
    #: A pick profile's ``context`` (:class:`~predictor.features.PickProfile`): append the extra columns.
    context: bool = False
    #: A place profile's ``order`` (:class:`~predictor.features.PlaceProfile`): append all extra
    #: columns, not only the paper's two.
    order: bool = False

    @classmethod
    def of(
        cls,
        rows: RowSet,
        test_rows: NDArray[np.int64],
        features: Any,
        shared: dict[Any, ProfileSweep] | None = None,
    ) -> ProfileSweep | None:
        """The sweep of ``test_rows`` for a fitted features step; ``None`` when it cannot be sliced.
        ``shared``: sweeps of the same rows already made, by their segments' filling and sigma; one
        that differs only in the extra columns takes their profiles (and is added to it)."""
        if not isinstance(features, PickProfile | PlaceProfile) or features.gap_fill not in SLICEABLE:
            return None
        if features.window != rows.window:
            return None
        context = bool(getattr(features, "context", False))
        order = bool(getattr(features, "order", False))
        source = (features.gap_fill, float(features.sigma_mm))
        if shared is not None and source in shared:
            return replace(shared[source], context=context, order=order)
        seg = rows.segments[test_rows]
        profile = vap(GAP_FILLERS[features.gap_fill](seg), np.float32(features.sigma_mm))
        first_valid = _first_valid(seg) if features.gap_fill == "hold" else None
        extra = rows.extra[test_rows].astype(np.float32)
        sweep = cls(rows.action, profile, first_valid, extra, rows.window, context, order)
        if shared is not None:
            shared[source] = sweep
        return sweep

    def at(self, shift: int) -> FloatArray:
        """The features step's output for the windows ending ``shift`` samples before the action."""
        return self.compose(self.windows_at(shift))

    def windows_at(self, shift: int) -> tuple[FloatArray, FloatArray | None]:
        """(own profile (rows, W), a pick's best partner's (rows, W); None for a place) of the
        windows ending ``shift`` samples before the action: what :meth:`at` puts before the extra
        columns, shared by the profiles that differ only in those (``context``, ``order``)."""
        start = self.profile.shape[2] - shift - self.window
        p = self.profile[:, :, start : start + self.window]
        own = self._masked(p[:, 0], 0, start)
        if self.action != "pick":
            return own, None
        n, channels = p.shape[:2]
        if channels == 1:  # no partners at all (best_partner's zeros)
            return own, np.zeros((n, self.window))
        sums = p[:, 1:].sum(axis=2)
        if self.first_valid is not None:  # a window opening in a gap: its lead is no attention
            r, c = np.nonzero(self.first_valid[:, 1:, start] > start)
            if len(r):
                lead = np.arange(start, start + self.window) < self.first_valid[r, c + 1, start, None]
                sums[r, c] = np.where(lead, np.float32(0.0), p[r, c + 1]).sum(axis=1)
        best = sums.argmax(axis=1)
        return own, self._masked(p[np.arange(n), best + 1], best + 1, start, copy=False)

    def _masked(
        self, p: FloatArray, channel: NDArray[np.int64] | int, start: int, copy: bool = True
    ) -> FloatArray:
        """The windows ``p`` (rows, W) of ``channel`` (per row, or one for all; a copy unless
        ``copy`` is false), the samples before each window's first valid one set to zero (bit for
        bit ``np.where``)."""
        out = np.array(p) if copy else p
        if self.first_valid is None:
            return out
        rows = np.arange(len(out))
        first = self.first_valid[rows, channel, start]
        lead_rows = np.flatnonzero(first > start)
        if len(lead_rows):
            lead = np.arange(start, start + self.window) < first[lead_rows, None]
            out[lead_rows] = np.where(lead, np.float32(0.0), out[lead_rows])
        return out

    def compose(self, windows: tuple[FloatArray, FloatArray | None]) -> FloatArray:
        """:meth:`at` from :meth:`windows_at`'s windows: the profiles, then this sweep's extra columns."""
        own, partner = windows
        if self.action == "pick":
            assert partner is not None
            return np.hstack([own, partner, self.extra] if self.context else [own, partner])
        return np.hstack([own, self.extra if self.order else self.extra[:, :PLACE_PAPER]])

    def base_key(self) -> tuple[Any, ...]:
        """Sweeps with the same key have the same :meth:`windows_at` (the same segments' profiles)."""
        return (self.action, id(self.profile), id(self.first_valid), self.window)


def _first_valid(seg: NDArray[np.float32]) -> NDArray[np.int32]:
    n = seg.shape[-1]
    pos = np.where(np.isnan(seg), n, np.arange(n, dtype=np.int32)).astype(np.int32)
    return np.flip(np.minimum.accumulate(np.flip(pos, -1), axis=-1), -1)


@dataclass(frozen=True)
class BaselineSweep:
    """A baseline's ``decision_function`` for every shift: ``values`` (rows, L) the VAP of the own
    distances (dwell) or the held distances (nearest); ``last_valid`` (rows, L) the index of the
    newest valid sample at or before each position (-1 if none; nearest only)."""

    values: NDArray[np.float32]
    last_valid: NDArray[np.int32] | None
    window: int
    #: The candidates that compete, for a ``valid_only`` baseline (None: all).
    valid: NDArray[np.bool_] | None = None
    #: A score that does not depend on the window (:class:`~predictor.models.NextStep`).
    static: FloatArray | None = None

    @classmethod
    def of(cls, rows: RowSet, test_rows: NDArray[np.int64], model: Any) -> BaselineSweep | None:
        if not isinstance(model, NearestGaze | Dwell | NextStep):
            return None
        if round(model.window_s * model.rate_hz) != rows.window:
            return None
        valid = rows.valid[test_rows] if model.valid_only else None
        if isinstance(model, NextStep):
            none = np.zeros((len(test_rows), 0), dtype=np.float32)
            return cls(none, None, rows.window, valid, model.static(rows.extra[test_rows]))
        own = rows.segments[test_rows, 0]
        if isinstance(model, Dwell):
            return cls(vap(own.astype(np.float32), model.sigma_mm), None, rows.window, valid)
        pos = np.where(np.isnan(own), -1, np.arange(own.shape[1], dtype=np.int32)).astype(np.int32)
        return cls(fill_hold(own), np.maximum.accumulate(pos, axis=1), rows.window, valid)

    def at(self, shift: int) -> FloatArray:
        end = self.values.shape[1] - shift
        if self.static is not None:
            score = self.static
        elif self.last_valid is None:
            score = np.asarray(self.values[:, end - self.window : end].sum(axis=1), dtype=np.float64)
        else:
            seen = self.last_valid[:, end - 1] >= end - self.window
            score = np.where(seen, -self.values[:, end - 1].astype(np.float64), -np.inf)
        return score if self.valid is None else restrict(score, self.valid)
