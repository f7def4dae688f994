"""Gaze and tip tracks rebuilt from segments."""

from __future__ import annotations

import numpy as np

from devices.participant.tracks import GAZE_REST_MM, TIP_REST_MM, GazeTrack, TipTrack, min_jerk
from runtime.messages import GazeSegment, TipSegment

MS = 1_000_000


def seg(start_ms: int, end_ms: int, a: tuple[float, float], b: tuple[float, float]) -> GazeSegment:
    return GazeSegment(t_ns=0, start_ns=start_ms * MS, end_ns=end_ms * MS, from_mm=a, to_mm=b)


def test_min_jerk_is_smooth_and_symmetric() -> None:
    s = np.linspace(0, 1, 101)
    v = np.array([min_jerk(float(x)) for x in s])
    assert v[0] == 0.0 and v[-1] == 1.0 and abs(v[50] - 0.5) < 1e-12
    assert np.all(np.diff(v) >= 0)
    assert min_jerk(-1.0) == 0.0 and min_jerk(2.0) == 1.0
    peak = np.max(np.diff(v)) / 0.01
    assert abs(peak - 1.875) < 0.01  # the peak velocity behind the "no jump" bound


def test_rest_before_any_segment_and_hold_after() -> None:
    gaze, tip = GazeTrack(), TipTrack()
    assert gaze.at(0) == GAZE_REST_MM and tip.at(123) == TIP_REST_MM
    gaze.add(seg(100, 140, GAZE_REST_MM, (10.0, 20.0)))
    assert gaze.at(99 * MS) == GAZE_REST_MM
    assert gaze.at(140 * MS) == (10.0, 20.0) and gaze.at(10_000 * MS) == (10.0, 20.0)
    mid = gaze.at(120 * MS)
    assert np.allclose(mid, np.add(GAZE_REST_MM, (10.0, 20.0)) / 2)


def test_segments_in_any_order_give_the_same_track() -> None:
    segments = [seg(100 * k, 100 * k + 30, (float(k), 0.0), (float(k + 1), 0.0)) for k in range(20)]
    a, b = GazeTrack(), GazeTrack()
    for s in segments:
        a.add(s)
    for s in reversed(segments):
        b.add(s)
    for t in range(0, 2100, 7):
        assert a.at(t * MS) == b.at(t * MS)


def test_a_segment_with_the_same_start_replaces_the_old_one() -> None:
    track = GazeTrack()
    track.add(seg(0, 10, (0.0, 0.0), (5.0, 5.0)))
    track.add(seg(0, 10, (0.0, 0.0), (9.0, 9.0)))
    assert len(track) == 1 and track.at(20 * MS) == (9.0, 9.0)


def test_old_segments_are_pruned_without_changing_the_answer() -> None:
    track = GazeTrack(keep_ns=500 * MS)
    prev = (0.0, 0.0)
    for k in range(5000):
        to = (float(k % 97), float(k % 89))
        track.add(seg(10 * k, 10 * k + 5, prev, to))
        prev = to
        assert track.at((10 * k + 7) * MS) == to
    assert len(track) < 200  # 50 live ones and a batch waiting to be dropped


def test_tip_track_moves_in_three_dimensions() -> None:
    track = TipTrack()
    track.add(
        TipSegment(t_ns=0, start_ns=0, end_ns=1000 * MS, from_mm=(0.0, 0.0, 100.0), to_mm=(100.0, 50.0, 20.0))
    )
    x, y, z = track.at(500 * MS)
    assert np.allclose((x, y, z), (50.0, 25.0, 60.0))
    assert track.at(2000 * MS) == (100.0, 50.0, 20.0)
