"""The measures of trials, pooled, and their summary (see :mod:`predictor.stats`)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from predictor.errors import DatasetError
from predictor.stats.fixations import fixations
from predictor.stats.looks import dwells, final_look
from predictor.stats.reading import TrialData, load_trial_data
from runtime.recording import find_recordings, read_session_metadata

LONG_LOSS_NS = 500_000_000


@dataclass
class Measures:
    """Everything measured, pooled over trials."""

    pick_s: list[float] = field(default_factory=list)
    place_s: list[float] = field(default_factory=list)
    mismatches: int = 0
    fixation_ms: list[float] = field(default_factory=list)
    final_pick_s: list[float] = field(default_factory=list)
    final_place_s: list[float] = field(default_factory=list)
    first_dest_s: list[float] = field(default_factory=list)
    samples: int = 0
    valid: int = 0
    short_losses: int = 0
    long_losses: int = 0
    minutes: float = 0.0
    trials: int = 0
    participants: set[str] = field(default_factory=set)


def measure_trial(trial: TrialData, into: Measures) -> None:
    """Add one trial's measures to ``into``."""
    start = next((e.t_ns for e in trial.events if e.kind == "trial_start"), int(trial.t_ns[0]))
    end = next((e.t_ns for e in trial.events if e.kind == "trial_complete"), int(trial.t_ns[-1]))
    cursor, pick, paused_at = start, None, None
    for ev in trial.events:
        if ev.kind == "trial_start":
            cursor, pick = ev.t_ns, None
        elif ev.kind == "paused":
            paused_at = ev.t_ns
        elif ev.kind == "resumed" and paused_at is not None:
            # the experimenter's pause is no part of the pick or place it interrupted
            cursor, paused_at = min(ev.t_ns, cursor + ev.t_ns - paused_at), None
        elif ev.kind == "pick" and ev.object_id is not None:
            into.pick_s.append((ev.t_ns - cursor) / 1e9)
            look = final_look(trial, ev.object_id, cursor, ev.t_ns)
            if look is not None:
                into.final_pick_s.append(look)
            cursor, pick = ev.t_ns, ev
        elif ev.kind == "place" and ev.object_id is not None and pick is not None:
            into.place_s.append((ev.t_ns - cursor) / 1e9)
            look = final_look(trial, ev.object_id, cursor, ev.t_ns)
            if look is not None:
                into.final_place_s.append(look)
            first = dwells(trial, ev.object_id, pick.t_ns, ev.t_ns)
            if first:
                into.first_dest_s.append((first[0][0] - pick.t_ns) / 1e9)
            cursor, pick = ev.t_ns, None
        elif ev.kind == "mismatch":
            into.mismatches += 1
            cursor, pick = ev.t_ns, None
    a, b = np.searchsorted(trial.t_ns, [start, end])
    t, xy, eye = trial.t_ns[a:b], trial.xy_mm[a:b], trial.eye_mm[a:b]
    into.fixation_ms += [(e - s) / 1e6 for s, e, _ in fixations(t, xy, eye)]
    invalid = np.isnan(xy[:, 0])
    into.samples += len(t)
    into.valid += int((~invalid).sum())
    for run_start, run_end in _runs(invalid):
        stop = t[run_end + 1] if run_end + 1 < len(t) else t[run_end]
        if stop - t[run_start] >= LONG_LOSS_NS:
            into.long_losses += 1
        else:
            into.short_losses += 1
    into.minutes += (end - start) / 60e9
    into.trials += 1
    into.participants.add(trial.participant)


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """``(first, last)`` index of every run of true values."""
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.diff(padded)
    return list(
        zip(np.flatnonzero(edges == 1).tolist(), (np.flatnonzero(edges == -1) - 1).tolist(), strict=True)
    )


def _mean_sd(values: list[float]) -> dict[str, float | int]:
    a = np.asarray(values)
    return {
        "mean": float(a.mean()) if a.size else math.nan,
        "sd": float(a.std(ddof=1)) if a.size > 1 else math.nan,
        "n": int(a.size),
    }


def _median(values: list[float]) -> dict[str, float | int]:
    return {"median": float(np.median(values)) if values else math.nan, "n": len(values)}


def summarise(m: Measures) -> dict[str, Any]:
    """The statistics as a JSON-ready mapping."""
    fix = np.asarray(m.fixation_ms)
    attempts = len(m.place_s) + m.mismatches
    return {
        "trials": m.trials,
        "participants": len(m.participants),
        "pick_s": _mean_sd(m.pick_s),
        "place_s": _mean_sd(m.place_s),
        "mismatch_rate": m.mismatches / attempts if attempts else math.nan,
        "fixation_ms": {
            "median": float(np.median(fix)) if fix.size else math.nan,
            "p10": float(np.percentile(fix, 10)) if fix.size else math.nan,
            "p90": float(np.percentile(fix, 90)) if fix.size else math.nan,
            "n": int(fix.size),
        },
        "final_look_before_pick_s": _median(m.final_pick_s),
        # of all picks: a pick without a look at its piece the stats can see counts as not
        "picks_final_look_from_0_5_s": (
            sum(x >= 0.5 for x in m.final_pick_s) / len(m.pick_s) if m.pick_s else math.nan
        ),
        "final_look_before_place_s": _median(m.final_place_s),
        "first_destination_look_after_pick_s": _median(m.first_dest_s),
        "valid_gaze_fraction": m.valid / m.samples if m.samples else math.nan,
        "short_losses_per_min": m.short_losses / m.minutes if m.minutes else math.nan,
        "long_losses_per_min": m.long_losses / m.minutes if m.minutes else math.nan,
    }


def measure(paths: Iterable[Path], include_practice: bool = False) -> Measures:
    """Measure every (non-practice) recording named or found under ``paths``."""
    m = Measures()
    for path in find_recordings(paths):
        if read_session_metadata(path, required=False).practice and not include_practice:
            continue
        measure_trial(load_trial_data(path), m)
    if not m.trials:
        raise DatasetError(f"no trials in {[str(p) for p in paths]}")
    return m
