"""The simulated motion capture and eye tracker: geometry round trips, faults, determinism."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from devices.participant.tracks import GazeTrack, TipTrack
from devices.simulated import SimulatedEyeTracker, SimulatedMocap, TrackerFaults
from runtime.config import SessionConfig, robot_geometry, screen_geometry
from runtime.geometry import Pose, gaze_on_screen, tip_on_screen
from runtime.messages import GazeSegment, TipSegment

MS = 1_000_000
S = 1_000_000_000
EYE_MM = (440.0, 250.0, 650.0)
SCREEN = screen_geometry(SessionConfig())
ROBOT = robot_geometry(SessionConfig())


def wandering_gaze(seconds: float, seed: int = 0) -> GazeTrack:
    """A gaze that saccades every 250 ms between random points on the screen."""
    rng = np.random.default_rng(seed)
    track = GazeTrack(keep_ns=1 << 62)
    prev = (442.8, 249.0)
    for k in range(int(seconds * 4)):
        to = (float(rng.uniform(50, 830)), float(rng.uniform(50, 450)))
        start = k * 250 * MS
        track.add(GazeSegment(t_ns=0, start_ns=start, end_ns=start + 40 * MS, from_mm=prev, to_mm=to))
        prev = to
    return track


def moving_tip() -> TipTrack:
    track = TipTrack()
    track.add(
        TipSegment(t_ns=0, start_ns=0, end_ns=S, from_mm=(442.8, 400.0, 250.0), to_mm=(150.0, 100.0, 20.0))
    )
    track.add(
        TipSegment(
            t_ns=0, start_ns=2 * S, end_ns=3 * S, from_mm=(150.0, 100.0, 20.0), to_mm=(700.0, 300.0, 30.0)
        )
    )
    return track


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(min(1.0, max(-1.0, c))))


def test_mocap_pose_puts_the_tip_on_the_track_and_points_into_the_screen() -> None:
    tip = moving_tip()
    mocap = SimulatedMocap(SCREEN, ROBOT, seed=1)
    for t in range(0, 4 * S, 37 * MS):
        position, quat, valid = mocap.sample(tip, t)
        pose = Pose.from_quat(position, quat)
        assert valid
        assert np.linalg.norm(tip_on_screen(SCREEN, ROBOT, pose) - np.array(tip.at(t))) < 1.5  # 0.2 mm noise
        assert angle_deg(pose.rotate(np.array([0.0, 0.0, -1.0])), -SCREEN.normal) < 20


def test_mocap_wobble_is_slow_and_small() -> None:
    mocap = SimulatedMocap(SCREEN, ROBOT, seed=2)
    r = [mocap.rotation(t) for t in range(0, 10 * S, 10 * MS)]
    steps = [angle_deg(a[:, 2], b[:, 2]) for a, b in itertools.pairwise(r)]
    assert max(steps) < 0.1  # degrees per 10 ms
    assert 0.5 < max(angle_deg(a[:, 2], r[0][:, 2]) for a in r) < 10


def test_perfect_tracker_ray_hits_the_true_gaze_point() -> None:
    gaze, tip = wandering_gaze(5), moving_tip()
    mocap = SimulatedMocap(SCREEN, ROBOT, seed=3)
    tracker = SimulatedEyeTracker(SCREEN, ROBOT, EYE_MM, TrackerFaults.none(), seed=3)
    for t in range(0, 5 * S, 13 * MS):
        pose = mocap.true_pose(tip, t)
        origin, direction, valid, pupil = tracker.sample(gaze, pose, t)
        assert valid and origin is not None and direction is not None and pupil is not None
        hit = gaze_on_screen(SCREEN, ROBOT, pose, np.array(origin), np.array(direction))
        assert hit is not None
        assert np.allclose(hit[0][:2], gaze.at(t), atol=1e-6)
        eye_to_point_mm = np.linalg.norm(tracker.eye_mm(t) - np.array([*gaze.at(t), 0.0]))
        assert abs(hit[1] - eye_to_point_mm) < 1e-6


def test_faulty_tracker_is_off_by_its_offset_plus_noise() -> None:
    gaze, tip = wandering_gaze(60), moving_tip()
    mocap = SimulatedMocap(SCREEN, ROBOT, seed=4)
    tracker = SimulatedEyeTracker(SCREEN, ROBOT, EYE_MM, TrackerFaults(), seed=4)
    tracker.start_trial(1)
    offset = math.hypot(*tracker.offset_deg)
    errors, valid = [], 0
    ts = range(0, 60 * S, round(S / 75))
    for t in ts:
        pose = mocap.true_pose(tip, t)
        origin, direction, ok, _ = tracker.sample(gaze, pose, t)
        if not ok:
            assert origin is None and direction is None
            continue
        valid += 1
        hit = gaze_on_screen(SCREEN, ROBOT, pose, np.array(origin), np.array(direction))
        assert hit is not None
        eye = tracker.eye_mm(t)
        true = np.array([*gaze.at(t), 0.0])
        errors.append(angle_deg(hit[0] - eye, true - eye))
    assert 0.85 <= valid / len(ts) <= 0.95, valid / len(ts)
    assert 0.2 < offset < 2.0
    assert abs(float(np.median(errors)) - offset) < 0.25
    assert max(errors) < offset + 5 * 0.3


def test_tracker_losses_have_plausible_rates_and_lengths() -> None:
    tracker = SimulatedEyeTracker(SCREEN, ROBOT, EYE_MM, TrackerFaults(), seed=5)
    dt = round(S / 75)
    valid = [tracker.valid_at(t) for t in range(0, 600 * S, dt)]
    gaps, run = [], 0
    for v in valid:
        if not v:
            run += 1
        elif run:
            gaps.append(run * dt / MS)
            run = 0
    per_min = len(gaps) / 10
    assert 40 <= per_min <= 60, per_min  # ~12.5 blinks + ~40 short losses + ~1.5 long, some merged
    assert 60 <= float(np.median(gaps)) <= 200
    assert sum(g > 400 for g in gaps) >= 8  # the head left the tracking box (every 30-60 s)


@pytest.mark.parametrize("seed", [0, 9])
def test_devices_are_deterministic_from_their_seeds(seed: int) -> None:
    gaze, tip = wandering_gaze(3), moving_tip()

    def record() -> list[object]:
        mocap = SimulatedMocap(SCREEN, ROBOT, seed=seed)
        tracker = SimulatedEyeTracker(SCREEN, ROBOT, EYE_MM, TrackerFaults(), seed=seed)
        out: list[object] = []
        for t in range(0, 3 * S, 13 * MS):
            out.append(mocap.sample(tip, t))
            out.append(tracker.sample(gaze, mocap.true_pose(tip, t), t))
        return out

    assert record() == record()


def test_tracker_faults_check_themselves() -> None:
    with pytest.raises(ValueError, match="blink_min_ms"):
        TrackerFaults(blink_min_ms=400.0, blink_max_ms=300.0)
    with pytest.raises(ValueError, match="noise_deg_rms"):
        TrackerFaults(noise_deg_rms=-1.0)
