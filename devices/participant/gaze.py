"""Turning a list of things to look at into timed fixations and saccades.

A saccade's duration follows the main sequence, ``intercept + slope × amplitude`` (about
21 ms + 2.2 ms/deg); fixation durations are lognormal. A window of time is filled by drawing
fixation durations until it is full and then stretching them all by the one factor that makes
them fit exactly, so the drawn distribution survives (the factor stays within about ±20 %).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from devices.participant.population import ParticipantParams
from runtime.messages import GameObject, GazeSegment, Vec2, Vec3

MS = 1_000_000


@dataclass(frozen=True)
class Aim:
    """One fixation to make: on which object, where exactly, and how much it matters.

    ``keep``: when time is short, aims with the lowest ``keep`` are dropped first.
    """

    target_id: str | None
    point_mm: Vec2
    keep: int = 1


def segment(start_ns: int, end_ns: int, a: Vec2, b: Vec2, target_id: str | None) -> GazeSegment:
    """A planned gaze segment (``t_ns`` is set when it is published)."""
    return GazeSegment(t_ns=0, start_ns=start_ns, end_ns=end_ns, from_mm=a, to_mm=b, target_id=target_id)


class GazePlanner:
    """Draws fixations and times saccades for one participant."""

    def __init__(self, params: ParticipantParams, rng: np.random.Generator, eye_mm: Vec3) -> None:
        self.params = params
        self.rng = rng
        self.eye_mm = np.asarray(eye_mm, dtype=np.float64)

    def amplitude_deg(self, a: Vec2, b: Vec2) -> float:
        """The visual angle between two screen points seen from the eyes."""
        va = np.array([a[0], a[1], 0.0]) - self.eye_mm
        vb = np.array([b[0], b[1], 0.0]) - self.eye_mm
        c = float(va @ vb / (np.linalg.norm(va) * np.linalg.norm(vb)))
        return math.degrees(math.acos(min(1.0, max(-1.0, c))))

    def saccade_ns(self, a: Vec2, b: Vec2) -> int:
        p = self.params
        return round((p.saccade_intercept_ms + p.saccade_slope_ms_per_deg * self.amplitude_deg(a, b)) * MS)

    def fixation_ns(self) -> int:
        p = self.params
        ms = p.fixation_median_ms * math.exp(p.fixation_sigma * float(self.rng.standard_normal()))
        return round(max(p.fixation_min_ms, ms) * MS)

    def aim(self, obj: GameObject, keep: int = 1) -> Aim:
        """A landing point on ``obj``: its centre plus a scatter of ``fixation_jitter`` sizes."""
        sd = self.params.fixation_jitter * obj.size_mm
        lim = 0.3 * obj.size_mm
        dx, dy = np.clip(self.rng.normal(0.0, sd, size=2), -lim, lim)
        return Aim(obj.id, (obj.x_mm + float(dx), obj.y_mm + float(dy)), keep)

    def _saccades_ns(self, p0: Vec2, aims: list[Aim], final: Aim) -> int:
        points = [p0, *(a.point_mm for a in aims), final.point_mm]
        return sum(self.saccade_ns(a, b) for a, b in itertools.pairwise(points))

    def approach(
        self,
        t0_ns: int,
        p0: Vec2,
        aims: list[Aim],
        filler: Callable[[], Aim],
        filler_at: int,
        final: Aim,
        t_land_ns: int,
    ) -> tuple[list[GazeSegment], int]:
        """Saccades from ``p0`` (leaving it at ``t0_ns``) through ``aims`` onto ``final``, landing at
        ``t_land_ns``. Too little time drops low-``keep`` aims; too much adds ``filler()`` aims at
        index ``filler_at``. Returns the segments and the landing time (later than asked only when
        not even the last saccade fits)."""
        aims = list(aims)
        durs = [self.fixation_ns() for _ in aims]

        def budget(seq: list[Aim]) -> int:
            return t_land_ns - t0_ns - self._saccades_ns(p0, seq, final)

        while aims and sum(durs) > 1.2 * budget(aims):
            drop = min(range(len(aims)), key=lambda i: (aims[i].keep, -i))
            del aims[drop], durs[drop]
        while True:
            d = self.fixation_ns()
            at = min(filler_at, len(aims))
            longer = [*aims[:at], filler(), *aims[at:]]
            if abs(budget(longer) - sum(durs) - d) >= abs(budget(aims) - sum(durs)):
                break
            aims, durs = longer, [*durs[:at], d, *durs[at:]]
        room = budget(aims)
        if room < 0:  # not even the final saccade fits: leave at once, land late
            aims, durs, room = [], [], 0
            t_land_ns = t0_ns + self.saccade_ns(p0, final.point_mm)
        scaled = _fit(durs, room)
        segments: list[GazeSegment] = []
        t, prev = t0_ns + (room if not aims else 0), p0
        for aim, dur in zip(aims, scaled, strict=True):
            end = t + self.saccade_ns(prev, aim.point_mm)
            short = self._undershoot(t, end, prev, aim, dur)
            if short:
                segments += short
            else:
                segments.append(segment(t, end, prev, aim.point_mm, aim.target_id))
            t, prev = end + dur, aim.point_mm
        start = t_land_ns - self.saccade_ns(prev, final.point_mm)
        segments.append(segment(start, t_land_ns, prev, final.point_mm, final.target_id))
        return segments, t_land_ns

    def _undershoot(self, t: int, end: int, a: Vec2, aim: Aim, fixation_ns: int) -> list[GazeSegment]:
        """With ``p_undershoot``, the saccade ``a`` -> ``aim`` landing at ``end`` as a primary
        saccade that falls 5-15 % short, a brief fixation (100-150 ms) and a corrective saccade,
        taking that time from the fixation that follows (Becker 1989: primary saccades undershoot
        by about 10 %, corrected after 100-150 ms). Nothing when the fixation is too short for it."""
        p = self.params.p_undershoot
        if p <= 0 or not self.rng.random() < p:
            return []
        k = float(self.rng.uniform(0.85, 0.95))
        b = aim.point_mm
        mid = (a[0] + k * (b[0] - a[0]), a[1] + k * (b[1] - a[1]))
        primary = t + self.saccade_ns(a, mid)
        pause = round(float(self.rng.uniform(100, 150)) * MS)
        corrected = primary + pause + self.saccade_ns(mid, b)
        if corrected > end + fixation_ns - round(self.params.fixation_min_ms * MS):
            return []  # the next saccade still leaves at ``end + fixation_ns``
        return [
            segment(t, primary, a, mid, aim.target_id),
            segment(primary + pause, corrected, mid, b, aim.target_id),
        ]

    def dwell(self, t_land_ns: int, p_land: Vec2, obj: GameObject, t_end_ns: int) -> list[GazeSegment]:
        """Refixations on ``obj`` from the landing at ``t_land_ns`` until ``t_end_ns``."""
        window = t_end_ns - t_land_ns
        durs = [self.fixation_ns()]
        points: list[Vec2] = []
        saccs: list[int] = []
        prev = p_land
        while True:
            d = self.fixation_ns()
            p = self.aim(obj).point_mm
            s = self.saccade_ns(prev, p)
            if abs(window - sum(durs) - sum(saccs) - s - d) >= abs(window - sum(durs) - sum(saccs)):
                break
            durs.append(d)
            points.append(p)
            saccs.append(s)
            prev = p
        scaled = _fit(durs, max(0, window - sum(saccs)))
        segments: list[GazeSegment] = []
        t, prev = t_land_ns + scaled[0], p_land
        for p, s, dur in zip(points, saccs, scaled[1:], strict=True):
            segments.append(segment(t, t + s, prev, p, obj.id))
            t, prev = t + s + dur, p
        return segments


def _fit(durations_ns: list[int], total_ns: int) -> list[int]:
    """``durations_ns`` stretched by one factor so they sum to exactly ``total_ns``."""
    if not durations_ns:
        return []
    scale = total_ns / sum(durations_ns)
    out = [round(d * scale) for d in durations_ns]
    out[-1] += total_ns - sum(out)
    return out
