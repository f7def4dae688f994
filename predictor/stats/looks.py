"""Dwells on an object and the final look at a target (see :mod:`predictor.stats`)."""

from __future__ import annotations

import numpy as np

from predictor.stats.reading import TrialData

MIN_DWELL_NS = 60_000_000
LOOK_RADIUS_SIZES = 0.75


def dwells(trial: TrialData, object_id: str, lo_ns: int, hi_ns: int) -> list[tuple[int, int]]:
    """Dwells ``(start_ns, end_ns)`` on ``object_id`` among the samples in ``[lo_ns, hi_ns)``."""
    a, b = np.searchsorted(trial.t_ns, [lo_ns, hi_ns])
    if b <= a or object_id not in trial.objects:
        return []
    t = trial.t_ns[a:b]
    positions, size = trial.objects[object_id]
    at = np.clip(np.searchsorted(trial.state_t_ns, t, side="right") - 1, 0, len(trial.state_t_ns) - 1)
    d = np.abs(trial.xy_mm[a:b] - positions[at])
    on = np.asarray((d <= LOOK_RADIUS_SIZES * size).all(axis=1))
    valid = ~np.isnan(trial.xy_mm[a:b, 0])
    out: list[tuple[int, int]] = []
    start = last = None
    for i in range(len(t)):
        if not valid[i]:
            continue
        if on[i]:
            if start is None:
                start = int(t[i])
            last = int(t[i])
        elif start is not None:
            out.append((start, int(t[i])))
            start = None
    if start is not None and last is not None:
        out.append((start, last))
    return [(s, e) for s, e in out if e - s >= MIN_DWELL_NS]


def final_look(trial: TrialData, target: str, start_ns: int, action_ns: int) -> float | None:
    looks = [s for s, _ in dwells(trial, target, start_ns, action_ns) if s >= start_ns]
    return (action_ns - looks[-1]) / 1e9 if looks else None
