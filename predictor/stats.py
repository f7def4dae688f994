"""Behaviour statistics of recordings: episode durations, fixations, looks and tracking losses.

``blockcopy stats RECORDINGS... [--json FILE] [--plots DIR]`` works on any recording with gaze
(``…/fusion/gaze``, :class:`~runtime.messages.ScreenGaze`), objects (``…/game/state``) and
pick/place events (``…/game/events``): live, batch or imported; objects may move (each look is
measured against the object's position in the newest state at or before the gaze sample).
Practice trials (metadata ``practice`` ``true``) are skipped unless asked for.

Definitions (also in ``docs/participant-model.md``, "Measured"):

- **Episodes** are cut as :mod:`predictor.episodes` cuts them: a *pick* episode runs from the trial
  start, the previous place or the previous mismatch to the trigger pull that picks; a *place*
  episode from the pick to the release that places. A mismatch ends its episode without a place
  episode. ``mismatch_rate`` = mismatches / (places + mismatches).
- **Fixations**: I-VT (Salvucci & Goldberg 2000) as Tobii's I-VT filter does it: a 3-sample moving
  median over valid samples, the angular velocity over the two neighbouring samples (visual angle
  at the recorded ``eye_distance_mm``, 650 mm when absent), samples below 30°/s are fixation
  samples; fixations closer than 75 ms and 0.5° are merged, and fixations shorter than 60 ms are
  dropped. A fixation lasts from its first to its last sample plus one sample interval. Invalid
  samples end a fixation.
- **Dwell** on an object: a run of samples whose gaze is within ``LOOK_RADIUS_SIZES`` × the
  object's size of its centre (a square 1.5 object sizes wide); invalid samples neither start nor
  end a dwell; dwells shorter than 60 ms are ignored.
- **Final look before a pick / place**: the time from the start of the last dwell on the picked
  piece / the placed cell that starts within the episode to the trigger pull / release; episodes
  without one (no look at the target) are not counted.
- **First destination look after a pick**: from the pick to the start of the first dwell on the
  cell where that piece is placed (place episodes only).
- **Tracking losses**: runs of invalid samples, lasting from the first invalid sample to the next
  valid one. *Short* losses last less than 500 ms (blinks included), *long* ones at least 500 ms
  (the head out of the tracking box); both per minute of trial time (trial start to trial
  complete). ``valid_gaze_fraction`` is over the same span.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from numpy.typing import NDArray

from predictor.errors import DatasetError
from runtime.messages import GameEvent, GameState, ScreenGaze
from runtime.recording import SESSION_METADATA, RecordingError, find_recordings, read_messages, read_metadata

log = logging.getLogger(__name__)

GAZE_STREAM = "/fusion/gaze"
STATE_STREAM = "/game/state"
EVENTS_STREAM = "/game/events"
DEFAULT_EYE_DISTANCE_MM = 650.0
IVT_THRESHOLD_DEG_S = 30.0
MERGE_GAP_NS = 75_000_000
MERGE_ANGLE_DEG = 0.5
MIN_FIXATION_NS = 60_000_000
MIN_DWELL_NS = 60_000_000
LOOK_RADIUS_SIZES = 0.75
LONG_LOSS_NS = 500_000_000
FloatArray = NDArray[np.float64]


@dataclass
class TrialData:
    """One trial's gaze samples (NaN where invalid), events and object positions over time."""

    path: str
    participant: str
    t_ns: NDArray[np.int64]
    xy_mm: FloatArray
    eye_mm: FloatArray
    events: list[GameEvent]
    state_t_ns: NDArray[np.int64]
    objects: dict[str, tuple[FloatArray, float]]  # id -> (positions per state (n, 2), size)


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


# --- reading ---------------------------------------------------------------------------------


def _topics(path: Path) -> list[str]:
    with open(path, "rb") as f:
        try:
            summary = make_reader(f).get_summary()
        except Exception as err:
            raise RecordingError(f"{path}: not a readable MCAP file ({err})") from err
    if summary is None:
        return []
    return [
        c.topic
        for c in summary.channels.values()
        if c.topic.endswith((GAZE_STREAM, STATE_STREAM, EVENTS_STREAM))
    ]


def load_trial_data(path: Path) -> TrialData:
    """The streams of one recording that the statistics need."""
    meta = read_metadata(path).get(SESSION_METADATA, {})
    gaze: list[ScreenGaze] = []
    states: list[GameState] = []
    events: list[GameEvent] = []
    for rec in read_messages(path, _topics(path)):
        m = rec.message
        if isinstance(m, ScreenGaze):
            gaze.append(m)
        elif isinstance(m, GameState):
            states.append(m)
        elif isinstance(m, GameEvent):
            events.append(m)
    if not gaze or not states or not events:
        raise DatasetError(
            f"{path}: needs gaze, game state and game events (got {len(gaze)}, {len(states)}, {len(events)})"
        )
    gaze.sort(key=lambda g: g.t_ns)
    states.sort(key=lambda s: s.t_ns)
    events.sort(key=lambda e: (e.t_ns, e.seq))
    t = np.array([g.t_ns for g in gaze], dtype=np.int64)
    xy = np.array(
        [(g.x_mm, g.y_mm) if g.valid and g.x_mm is not None else (math.nan, math.nan) for g in gaze]
    )
    eye = np.array([g.eye_distance_mm if g.eye_distance_mm is not None else math.nan for g in gaze])
    ids = list(dict.fromkeys(o.id for s in states for o in s.objects))
    col = {oid: j for j, oid in enumerate(ids)}
    pos = np.full((len(states), len(ids), 2), math.nan)
    sizes = dict.fromkeys(ids, 0.0)
    for i, s in enumerate(states):
        for o in s.objects:
            pos[i, col[o.id]] = (o.x_mm, o.y_mm)
            sizes[o.id] = o.size_mm
    objects: dict[str, tuple[FloatArray, float]] = {}
    for oid, j in col.items():
        p = pos[:, j]
        idx = np.where(np.isnan(p[:, 0]), 0, np.arange(len(p)))  # a missing object stays put
        objects[oid] = (p[np.maximum.accumulate(idx)], sizes[oid])
    state_t = np.array([s.t_ns for s in states], dtype=np.int64)
    return TrialData(str(path), meta.get("participant", ""), t, xy, eye, events, state_t, objects)


# --- fixations -------------------------------------------------------------------------------


def _median3(a: FloatArray) -> FloatArray:
    out = a.copy()
    if len(a) >= 3:
        out[1:-1] = np.median(np.stack([a[:-2], a[1:-1], a[2:]]), axis=0)
    return out


def fixations(
    t_ns: NDArray[np.int64], xy_mm: FloatArray, eye_mm: FloatArray
) -> list[tuple[int, int, FloatArray]]:
    """I-VT fixations: ``(start_ns, end_ns, centre_mm)`` each (see the module docstring)."""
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


# --- looks -----------------------------------------------------------------------------------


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


def _final_look(trial: TrialData, target: str, start_ns: int, action_ns: int) -> float | None:
    looks = [s for s, _ in dwells(trial, target, start_ns, action_ns) if s >= start_ns]
    return (action_ns - looks[-1]) / 1e9 if looks else None


# --- measuring -------------------------------------------------------------------------------


def measure_trial(trial: TrialData, into: Measures) -> None:
    """Add one trial's measures to ``into``."""
    start = next((e.t_ns for e in trial.events if e.kind == "trial_start"), int(trial.t_ns[0]))
    end = next((e.t_ns for e in trial.events if e.kind == "trial_complete"), int(trial.t_ns[-1]))
    cursor, pick = start, None
    for ev in trial.events:
        if ev.kind == "trial_start":
            cursor, pick = ev.t_ns, None
        elif ev.kind == "pick" and ev.object_id is not None:
            into.pick_s.append((ev.t_ns - cursor) / 1e9)
            look = _final_look(trial, ev.object_id, cursor, ev.t_ns)
            if look is not None:
                into.final_pick_s.append(look)
            cursor, pick = ev.t_ns, ev
        elif ev.kind == "place" and ev.object_id is not None and pick is not None:
            into.place_s.append((ev.t_ns - cursor) / 1e9)
            look = _final_look(trial, ev.object_id, cursor, ev.t_ns)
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
        meta = read_metadata(path).get(SESSION_METADATA, {})
        if meta.get("practice", "false").lower() == "true" and not include_practice:
            continue
        measure_trial(load_trial_data(path), m)
    if not m.trials:
        raise DatasetError(f"no trials in {[str(p) for p in paths]}")
    return m


# --- output ----------------------------------------------------------------------------------


def _table(stats: dict[str, Any]) -> Any:
    from rich.table import Table

    table = Table(title=f"{stats['trials']} trials, {stats['participants']} participants")
    table.add_column("statistic")
    table.add_column("value", justify="right")
    for name in ("pick_s", "place_s"):
        s = stats[name]
        table.add_row(f"{name[:-2]} episode (s)", f"{s['mean']:.2f} ± {s['sd']:.2f} (n={s['n']})")
    table.add_row("mismatch rate", f"{stats['mismatch_rate']:.1%}")
    f = stats["fixation_ms"]
    table.add_row(
        "fixation (ms)", f"median {f['median']:.0f} (p10 {f['p10']:.0f}, p90 {f['p90']:.0f}, n={f['n']})"
    )
    for name, label in (
        ("final_look_before_pick_s", "final look before pick (s)"),
        ("final_look_before_place_s", "final look before place (s)"),
        ("first_destination_look_after_pick_s", "first destination look after pick (s)"),
    ):
        table.add_row(label, f"median {stats[name]['median']:.2f} (n={stats[name]['n']})")
    table.add_row("valid gaze", f"{stats['valid_gaze_fraction']:.1%}")
    table.add_row("short losses (< 0.5 s, blinks incl.) / min", f"{stats['short_losses_per_min']:.1f}")
    table.add_row("long losses (>= 0.5 s) / min", f"{stats['long_losses_per_min']:.2f}")
    return table


def write_plots(m: Measures, out: Path) -> list[Path]:
    """Histograms of the episode durations, fixations and looks as PNGs in ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, values, unit in (
        ("episodes", (m.pick_s, m.place_s), "s"),
        ("fixations", (m.fixation_ms,), "ms"),
        ("final_looks", (m.final_pick_s, m.final_place_s), "s"),
        ("first_destination_look", (m.first_dest_s,), "s"),
    ):
        fig, ax = plt.subplots(figsize=(6, 4))
        labels = {"episodes": ("pick", "place"), "final_looks": ("before pick", "before place")}.get(
            name, (name,)
        )
        for v, label in zip(values, labels, strict=True):
            ax.hist(v, bins=40, alpha=0.6, label=label)
        ax.set_xlabel(unit)
        ax.set_ylabel("count")
        ax.set_title(name.replace("_", " "))
        ax.legend()
        path = out / f"{name}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written


def stats_main(
    recordings: list[Path], json_out: Path | None, plots: Path | None, include_practice: bool
) -> int:
    """``blockcopy stats``: print the table; write the JSON and the plots when asked."""
    from rich.console import Console

    console = Console()
    try:
        m = measure(recordings, include_practice)
    except (DatasetError, RecordingError) as err:
        console.print(f"stats: {err}")
        return 2
    stats = summarise(m)
    console.print(_table(stats))
    if json_out is not None:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        json_out.write_text(json.dumps(stats, indent=2, sort_keys=True))
    if plots is not None:
        write_plots(m, plots)
    return 0
