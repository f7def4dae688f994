"""I-VT fixations (Salvucci & Goldberg 2000), as Tobii's I-VT filter finds them (see
:mod:`predictor.stats`)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from predictor.stats.reading import FloatArray

DEFAULT_EYE_DISTANCE_MM = 650.0
IVT_THRESHOLD_DEG_S = 30.0
MERGE_GAP_NS = 75_000_000
MERGE_ANGLE_DEG = 0.5
MIN_FIXATION_NS = 60_000_000


def _median3(a: FloatArray) -> FloatArray:
    out = a.copy()
    if len(a) >= 3:
        out[1:-1] = np.median(np.stack([a[:-2], a[1:-1], a[2:]]), axis=0)
    return out


def fixations(
    t_ns: NDArray[np.int64], xy_mm: FloatArray, eye_mm: FloatArray
) -> list[tuple[int, int, FloatArray]]:
    """I-VT fixations: ``(start_ns, end_ns, centre_mm)`` each (see :mod:`predictor.stats`)."""
    if len(t_ns) < 3:
        return []
    dist = np.where(np.isnan(eye_mm), DEFAULT_EYE_DISTANCE_MM, eye_mm)
    smooth = np.column_stack([_median3(xy_mm[:, 0]), _median3(xy_mm[:, 1])])
    step_ns = float(np.median(np.diff(t_ns)))
    d_mm = np.full(len(t_ns), math.nan)
    d_mm[1:-1] = np.hypot(*(smooth[2:] - smooth[:-2]).T)
    dt_s = np.full(len(t_ns), math.nan)
    dt_s[1:-1] = (t_ns[2:] - t_ns[:-2]) / 1e9
    velocity = np.degrees(2 * np.arctan(d_mm / 2 / dist)) / dt_s
    is_fix = velocity < IVT_THRESHOLD_DEG_S  # NaN (invalid neighbours) is not a fixation sample
    runs: list[tuple[int, int]] = []
    start = None
    for i, f in enumerate(is_fix.tolist()):
        if f and start is None:
            start = i
        elif not f and start is not None:
            runs.append((start, i - 1))
            start = None
    if start is not None:
        runs.append((start, len(t_ns) - 1))
    merged: list[list[int]] = []
    for a, b in runs:
        if merged:
            pa, pb = merged[-1]
            gap = t_ns[a] - t_ns[pb]
            c1, c2 = np.nanmean(smooth[pa : pb + 1], axis=0), np.nanmean(smooth[a : b + 1], axis=0)
            angle = math.degrees(math.atan(float(np.hypot(*(c2 - c1))) / float(np.nanmean(dist[a : b + 1]))))
            if gap < MERGE_GAP_NS and angle < MERGE_ANGLE_DEG and not np.isnan(xy_mm[pb:a, 0]).any():
                merged[-1][1] = b
                continue
        merged.append([a, b])
    out = []
    for a, b in merged:
        start_ns, end_ns = int(t_ns[a]), int(t_ns[b] + step_ns)
        if end_ns - start_ns >= MIN_FIXATION_NS:
            out.append((start_ns, end_ns, np.nanmean(smooth[a : b + 1], axis=0)))
    return out
