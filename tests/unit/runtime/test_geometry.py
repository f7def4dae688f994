"""Geometry against hand-computed cases."""

import math

import numpy as np
import pytest

from runtime.geometry import (
    GeometryError,
    Pose,
    RobotGeometry,
    Screen,
    body_pose_for_tip,
    gaze_on_screen,
    look_rotation,
    matrix_to_quat,
    quat_to_matrix,
    tip_on_screen,
)

# A 1000 x 500 mm screen in the x-y plane of the mocap frame, top-left at (0, 1, 0), y down:
# its normal (towards the viewer) is x × (−y) = −z.
SCREEN = Screen.build(1000.0, 500.0, (0.0, 1.0, 0.0), (1.0, 0.0, 0.0), (0.0, -1.0, 0.0))
IDENTITY = Pose.from_quat((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))


def test_screen_frame_maps_corners_and_normal() -> None:
    assert np.allclose(SCREEN.normal, (0.0, 0.0, -1.0))
    assert np.allclose(SCREEN.to_screen_mm(np.array([0.5, 0.75, -0.2])), (500.0, 250.0, 200.0))
    assert np.allclose(SCREEN.to_world_m(np.array([500.0, 250.0, 200.0])), (0.5, 0.75, -0.2))


def test_ray_straight_at_the_screen() -> None:
    hit = SCREEN.intersect(np.array([0.25, 0.9, -0.6]), np.array([0.0, 0.0, 1.0]))
    assert hit is not None
    point, distance = hit
    assert np.allclose(point, (250.0, 100.0, 0.0))
    assert distance == pytest.approx(600.0)


def test_oblique_ray_hand_computed() -> None:
    # From (0.5, 0.75, -0.4) towards +z and +x at 45°: hits 400 mm to the right.
    hit = SCREEN.intersect(np.array([0.5, 0.75, -0.4]), np.array([1.0, 0.0, 1.0]))
    assert hit is not None
    assert np.allclose(hit[0], (900.0, 250.0, 0.0))
    assert hit[1] == pytest.approx(400.0 * math.sqrt(2))


def test_parallel_ray_and_ray_pointing_away_have_no_hit() -> None:
    assert SCREEN.intersect(np.array([0.5, 0.75, -0.4]), np.array([1.0, 0.0, 0.0])) is None
    assert SCREEN.intersect(np.array([0.5, 0.75, -0.4]), np.array([0.0, 0.0, -1.0])) is None
    # origin behind the screen, looking further away from the viewer
    assert SCREEN.intersect(np.array([0.5, 0.75, 0.3]), np.array([0.0, 0.0, 1.0])) is None
    assert SCREEN.intersect(np.array([0.5, 0.75, -0.4]), np.array([0.0, 0.0, 0.0])) is None


def test_hit_off_the_screen_is_reported_outside() -> None:
    hit = SCREEN.intersect(np.array([1.5, 0.75, -0.4]), np.array([0.0, 0.0, 1.0]))
    assert hit is not None
    assert hit[0][0] == pytest.approx(1500.0)
    assert not SCREEN.contains(hit[0][0], hit[0][1])
    assert SCREEN.contains(500.0, 250.0)


def test_quaternion_round_trip_and_known_rotation() -> None:
    # 90° about +Y: x → −z
    q = (0.0, math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4))
    m = quat_to_matrix(q)
    assert np.allclose(m @ np.array([1.0, 0.0, 0.0]), (0.0, 0.0, -1.0))
    assert np.allclose(matrix_to_quat(m), q)
    with pytest.raises(GeometryError):
        quat_to_matrix((0.0, 0.0, 0.0, 0.0))


def test_rotated_robot_tip_and_gaze() -> None:
    # The body is turned 90° about +Y; the tip sits 0.2 m along body −Z, which is world −X.
    q = (0.0, math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4))
    robot = RobotGeometry(np.array([0.0, 0.0, -0.2]), IDENTITY)
    body = Pose.from_quat((0.6, 0.75, -0.1), q)
    assert np.allclose(tip_on_screen(SCREEN, robot, body), (400.0, 250.0, 100.0))
    # A tracker-frame ray along body +X = world −Z (away from the screen): no hit.
    assert gaze_on_screen(SCREEN, robot, body, np.zeros(3), np.array([1.0, 0.0, 0.0])) is None
    # Along body −X = world +Z: straight onto the screen at the body's x, y.
    hit = gaze_on_screen(SCREEN, robot, body, np.zeros(3), np.array([-1.0, 0.0, 0.0]))
    assert hit is not None and np.allclose(hit[0], (600.0, 250.0, 0.0))
    assert hit[1] == pytest.approx(100.0)


def test_tracker_mount_offsets_the_ray_origin() -> None:
    mount = Pose.from_quat((0.0, 0.1, 0.0), (0.0, 1.0, 0.0, 0.0))  # 180° about Y, 10 cm up
    robot = RobotGeometry(np.array([0.0, 0.0, -0.2]), mount)
    body = Pose.from_quat((0.5, 0.75, -0.5), (0.0, 0.0, 0.0, 1.0))
    # tracker +Z is body −Z = world −Z; a ray along tracker −Z goes to world +Z (onto the screen)
    hit = gaze_on_screen(SCREEN, robot, body, np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.0, -1.0]))
    assert hit is not None and np.allclose(hit[0], (500.0, 150.0, 0.0))
    origin_m, direction = robot.ray_to_world(body, np.array([10.0, 0.0, 0.0]), np.array([0.0, 0.0, -1.0]))
    back = robot.ray_to_tracker(body, origin_m, direction)
    assert np.allclose(back[0], (10.0, 0.0, 0.0)) and np.allclose(back[1], (0.0, 0.0, -1.0))


def test_body_pose_for_tip_inverts_tip_on_screen() -> None:
    robot = RobotGeometry(np.array([0.0, 0.0, -0.18]), IDENTITY)
    rot = look_rotation(-SCREEN.normal, np.array([0.0, 1.0, 0.0]))
    body = body_pose_for_tip(SCREEN, robot, np.array([300.0, 200.0, 40.0]), rot)
    assert np.allclose(tip_on_screen(SCREEN, robot, body), (300.0, 200.0, 40.0))
    with pytest.raises(GeometryError):
        look_rotation(np.array([0.0, 1.0, 0.0]), np.array([0.0, 1.0, 0.0]))


def test_degenerate_screen_axes_are_rejected() -> None:
    with pytest.raises(GeometryError):
        Screen.build(1.0, 1.0, (0, 0, 0), (1, 0, 0), (2, 0, 0))
