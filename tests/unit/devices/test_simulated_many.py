"""The vectorised device paths (``at_many``, ``sample_many``, ``tips_many``, ``gaze_many``) against
the scalar ones the live backends use: same values, same random draws."""

from __future__ import annotations

import numpy as np
import pytest

from devices.fusion import POSE_LAG_NS, Fusion
from devices.participant.tracks import GazeTrack, TipTrack
from devices.simulated import SimulatedEyeTracker, SimulatedMocap, TrackerFaults
from runtime.config import SessionConfig, robot_geometry, screen_geometry
from runtime.messages import GazeRay, GazeSegment, RigidBodyPose, TipSegment

MS = 1_000_000


def tracks() -> tuple[GazeTrack, TipTrack]:
    gaze, tip = GazeTrack(), TipTrack()
    rng = np.random.default_rng(3)
    t = 0
    for _ in range(40):
        a, b = tuple(rng.uniform(0, 400, 2)), tuple(rng.uniform(0, 400, 2))
        gaze.add(GazeSegment(t_ns=0, start_ns=t, end_ns=t + 40 * MS, from_mm=a, to_mm=b))
        c, d = tuple(rng.uniform(0, 400, 3)), tuple(rng.uniform(0, 400, 3))
        tip.add(TipSegment(t_ns=0, start_ns=t + 5 * MS, end_ns=t + 300 * MS, from_mm=c, to_mm=d))
        t += int(rng.integers(100, 400)) * MS
    return gaze, tip


TIMES = np.arange(0, 4_000 * MS, 13_333_333, dtype=np.int64)


def test_tracks_at_many_equal_at_exactly() -> None:
    gaze, tip = tracks()
    assert np.array_equal(gaze.at_many(TIMES), np.array([gaze.at(int(t)) for t in TIMES]))
    assert np.array_equal(tip.at_many(TIMES), np.array([tip.at(int(t)) for t in TIMES]))
    assert np.array_equal(GazeTrack().at_many(TIMES[:3]), np.array([GazeTrack().at(0)] * 3))


def geometry() -> tuple[object, object]:
    config = SessionConfig()
    return screen_geometry(config), robot_geometry(config)


def test_mocap_sample_many_matches_sample() -> None:
    screen, robot = geometry()
    _, tip = tracks()
    one, many = SimulatedMocap(screen, robot, seed=5), SimulatedMocap(screen, robot, seed=5)  # type: ignore[arg-type]
    scalar = [one.sample(tip, int(t)) for t in TIMES]
    positions, quats, valid = many.sample_many(tip, TIMES[:100])
    p2, q2, _ = many.sample_many(tip, TIMES[100:])
    np.testing.assert_allclose(np.vstack([positions, p2]), [s[0] for s in scalar], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.vstack([quats, q2]), [s[1] for s in scalar], rtol=0, atol=1e-12)
    assert valid.all()


@pytest.mark.parametrize("faults", [TrackerFaults(), TrackerFaults.none()])
def test_eyetracker_sample_many_matches_sample(faults: TrackerFaults) -> None:
    screen, robot = geometry()
    gaze, tip = tracks()
    mocap = SimulatedMocap(screen, robot, seed=5)  # type: ignore[arg-type]
    one = SimulatedEyeTracker(screen, robot, (442.8, 300.0, 650.0), faults, seed=9)  # type: ignore[arg-type]
    many = SimulatedEyeTracker(screen, robot, (442.8, 300.0, 650.0), faults, seed=9)  # type: ignore[arg-type]
    scalar = [one.sample(gaze, mocap.true_pose(tip, int(t)), int(t)) for t in TIMES]
    parts = []
    for chunk in np.array_split(TIMES, 7):
        rotations, translations = mocap.true_poses_many(tip, chunk)
        parts.append(many.sample_many(gaze, rotations, translations, chunk))
    valid = np.concatenate([p[2] for p in parts])
    assert list(valid) == [s[2] for s in scalar]
    if faults.blink_per_min:
        assert 0.5 < valid.mean() < 0.99
    origins = np.vstack([p[0] for p in parts])[valid]
    directions = np.vstack([p[1] for p in parts])[valid]
    np.testing.assert_allclose(origins, [s[0] for s in scalar if s[2]], rtol=0, atol=1e-9)
    np.testing.assert_allclose(directions, [s[1] for s in scalar if s[2]], rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        np.concatenate([p[3] for p in parts])[valid], [s[3] for s in scalar if s[2]], rtol=0, atol=1e-12
    )


def test_fusion_many_matches_on_pose_and_on_gaze() -> None:
    screen, robot = geometry()
    gaze, tip = tracks()
    mocap = SimulatedMocap(screen, robot, seed=5)  # type: ignore[arg-type]
    tracker = SimulatedEyeTracker(screen, robot, (442.8, 300.0, 650.0), seed=9)  # type: ignore[arg-type]
    fusion = Fusion(screen, robot)  # type: ignore[arg-type]
    positions, quats, _ = mocap.sample_many(tip, TIMES)
    rotations, translations = mocap.true_poses_many(tip, TIMES)
    origins, directions, valid, _ = tracker.sample_many(gaze, rotations, translations, TIMES)
    matrices = fusion.pose_matrices(quats)
    tips = fusion.tips_many(matrices, positions)
    # fusion pairs each gaze sample with the newest pose taken POSE_LAG_NS before it
    at = np.searchsorted(TIMES, TIMES - POSE_LAG_NS, side="right") - 1
    known = at >= 0
    at = np.maximum(at, 0)
    points, distance, hit, on = fusion.gaze_many(matrices[at], positions[at], origins, directions)
    hit &= known
    on &= known
    for i, t in enumerate(TIMES):
        pose = RigidBodyPose(
            t_ns=int(t),
            device_t_ns=0,
            frame_number=i,
            body_id=1,
            body_name="robot",
            position_m=tuple(positions[i]),
            orientation_xyzw=tuple(quats[i]),
            mean_error_m=0.0,
            valid=True,
        )
        tp = fusion.on_pose(pose)
        np.testing.assert_allclose((tp.x_mm, tp.y_mm, tp.z_mm), tips[i], rtol=0, atol=1e-9)
        ray = GazeRay(
            t_ns=int(t),
            device_t_ns=0,
            valid=bool(valid[i]),
            origin_mm=tuple(origins[i]) if valid[i] else None,
            direction=tuple(directions[i]) if valid[i] else None,
        )
        sg = fusion.on_gaze(ray)
        assert sg.valid == hit[i] and sg.on_screen == on[i]
        if sg.valid:
            np.testing.assert_allclose(
                (sg.x_mm, sg.y_mm, sg.eye_distance_mm), (*points[i], distance[i]), atol=1e-9
            )
