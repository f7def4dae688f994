"""Gaze samples onto a uniform time grid, and the three ways of filling tracking gaps.

Resampling: the grid starts at the first gaze sample and steps ``1/rate_hz``. A grid point between
two valid samples at most ``1.5`` source periods apart is linearly interpolated between them; a grid
point next to a gap takes the nearest valid sample if it lies within half a grid period; every other
grid point is a gap (NaN). At the tracker's own rate (75 Hz) this copies each sample to its grid
point (up to clock jitter) and keeps every invalid sample a gap, so the gap-filling choice below is
never pre-empted by the resampler.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal, TypeAlias

import numpy as np
from numpy.typing import NDArray

GapFill: TypeAlias = Literal["zero", "hold", "interpolate"]
GAP_FILLS: tuple[GapFill, ...] = ("zero", "hold", "interpolate")

#: Float arrays: float64, or float32 where memory traffic matters (profiles, distance segments).
FloatArray: TypeAlias = NDArray[np.floating[Any]]


def grid_ns(start_ns: int, end_ns: int, rate_hz: float) -> NDArray[np.int64]:
    """Grid times from ``start_ns`` up to ``end_ns`` inclusive, at ``rate_hz``."""
    n = int(np.floor((end_ns - start_ns) * rate_hz / 1e9 + 1e-6)) + 1
    return start_ns + np.round(np.arange(max(n, 0)) * (1e9 / rate_hz)).astype(np.int64)


def resample(t_ns: NDArray[np.int64], values: FloatArray, grid: NDArray[np.int64]) -> FloatArray:
    """``values`` (n, k), NaN rows where invalid, at sample times ``t_ns``, onto ``grid``."""
    valid = ~np.isnan(values).any(axis=1)
    tv, vv = t_ns[valid], values[valid]
    out = np.full((len(grid), values.shape[1]), np.nan)
    if len(tv) == 0:
        return out
    period_ns = float(np.median(np.diff(t_ns))) if len(t_ns) > 1 else 1e9
    grid_period_ns = float(np.median(np.diff(grid))) if len(grid) > 1 else period_ns
    nxt = np.clip(np.searchsorted(tv, grid, side="left"), 1, max(len(tv) - 1, 1))
    prv = nxt - 1
    if len(tv) > 1:
        span = (tv[nxt] - tv[prv]).astype(np.float64)
        frac = np.clip((grid - tv[prv]) / np.maximum(span, 1.0), 0.0, 1.0)
        inside = (grid >= tv[prv]) & (grid <= tv[nxt]) & (span <= 1.5 * period_ns)
        lerp = vv[prv] + (vv[nxt] - vv[prv]) * frac[:, None]
        out[inside] = lerp[inside]
    nearest = np.clip(np.searchsorted(tv, grid), 0, len(tv) - 1)
    left = np.clip(nearest - 1, 0, len(tv) - 1)
    pick = np.where(np.abs(tv[left] - grid) < np.abs(tv[nearest] - grid), left, nearest)
    close = (np.abs(tv[pick] - grid) <= grid_period_ns / 2) & np.isnan(out).any(axis=1)
    out[close] = vv[pick[close]]
    return out


def fill_zero(d: FloatArray) -> FloatArray:
    """Gaps stay NaN; :func:`vap` turns them into zero attention."""
    return d


def fill_hold(d: FloatArray) -> FloatArray:
    """Each gap holds the last valid value before it (along the last axis); a leading gap stays NaN."""
    n = d.shape[-1]
    if d.size == 0:
        return np.array(d)
    idx = np.where(np.isnan(d), 0, np.arange(n))
    np.maximum.accumulate(idx, axis=-1, out=idx)
    # one gather from the flat array (what take_along_axis does, without building its index grid:
    # the live predictor calls this at each gaze sample)
    flat = np.ascontiguousarray(d).reshape(-1, n)
    idx = idx.reshape(-1, n)
    idx += np.arange(0, flat.size, n)[:, None]
    return flat.ravel()[idx].reshape(d.shape)


def hold_rows(a: FloatArray) -> FloatArray:
    """Each row whose first column is NaN holds the last valid row before it (an object missing
    from a game state stays where it was); leading NaN rows take the first row (NaN if it is)."""
    idx = np.where(np.isnan(a[:, 0]), 0, np.arange(len(a)))
    np.maximum.accumulate(idx, out=idx)
    return a[idx]


def fill_interpolate(d: FloatArray) -> FloatArray:
    """Each inner gap is linearly interpolated between its neighbours; a trailing gap holds the last
    valid value; a leading gap stays NaN (nothing is known before it)."""
    n = d.shape[-1]
    pos = np.arange(n)
    nan = np.isnan(d)
    prev_idx = np.maximum.accumulate(np.where(nan, -1, pos), axis=-1)
    next_idx = np.flip(np.minimum.accumulate(np.flip(np.where(nan, n, pos), -1), axis=-1), -1)
    prev_v = np.take_along_axis(d, np.clip(prev_idx, 0, n - 1), axis=-1)
    next_v = np.take_along_axis(d, np.clip(next_idx, 0, n - 1), axis=-1)
    span = np.maximum(next_idx - prev_idx, 1)
    frac = (pos - prev_idx) / span
    inner = np.where(nan & (prev_idx >= 0) & (next_idx < n), prev_v + (next_v - prev_v) * frac, d)
    return np.where(nan & (prev_idx >= 0) & (next_idx >= n), prev_v, inner)


GAP_FILLERS: dict[str, Callable[[FloatArray], FloatArray]] = {
    "zero": fill_zero,
    "hold": fill_hold,
    "interpolate": fill_interpolate,
}


def vap(d_mm: FloatArray, sigma_mm: float | np.floating[Any]) -> FloatArray:
    """The visual attention profile exp(-d²/2σ²) in ``d_mm``'s dtype; NaN (no gaze) is zero attention."""
    p = np.square(d_mm)
    p *= -0.5 / (sigma_mm * sigma_mm)
    np.exp(p, out=p)
    np.copyto(p, 0.0, where=np.isnan(p))
    return p
