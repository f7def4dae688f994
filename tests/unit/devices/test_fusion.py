"""Fusion's pure core on poses and rays the bus would not pass, or that meet the screen far away:
an invalid sample, never an exception or an absurd valid one."""

from __future__ import annotations

import msgspec
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from devices.fusion import Fusion
from runtime.config import SessionConfig, robot_geometry, screen_geometry
from runtime.messages import MAX_ABS_MM, GazeRay, RigidBodyPose
from tests.support.samples import SAMPLES

CONFIG = SessionConfig()
POSE = next(s for s in SAMPLES if isinstance(s, RigidBodyPose))


def fusion() -> Fusion:
    return Fusion(screen_geometry(CONFIG), robot_geometry(CONFIG))


unusable = st.tuples(*[st.floats(-1e-7, 1e-7) | st.just(float("nan")) | st.just(float("inf"))] * 4)


@settings(max_examples=100, deadline=None)
@given(q=unusable)
def test_a_pose_with_no_rotation_gives_an_invalid_tip(q: tuple[float, float, float, float]) -> None:
    f = fusion()
    tip = f.on_pose(msgspec.structs.replace(POSE, orientation_xyzw=q))
    assert not tip.valid and f.pose is None and f.pose_at(POSE.t_ns) is None


def test_a_ray_grazing_the_screen_gives_no_gaze_point() -> None:
    f = fusion()
    f.on_pose(msgspec.structs.replace(POSE, position_m=(0.0, 1.0, 0.5), orientation_xyzw=(0, 0, 0, 1.0)))
    # a ray along the tracker's x axis, tilted by 1e-9 towards the screen: it meets it 450 km away
    ray = GazeRay(
        t_ns=POSE.t_ns + 10**9,
        device_t_ns=0,
        origin_mm=(0.0, 0.0, 0.0),
        direction=(1.0, 0.0, 1e-9),
        valid=True,
    )
    gaze = f.on_gaze(ray)
    assert not gaze.valid and gaze.x_mm is None
    rotations = Fusion.pose_matrices(np.array([[0.0, 0.0, 0.0, 1.0]]))
    points, distance, hit, _ = f.gaze_many(
        rotations, np.array([[0.0, 1.0, 0.5]]), np.zeros((1, 3)), np.array([[1.0, 0.0, 1e-9]])
    )
    assert not hit[0], (points, distance)


@pytest.mark.parametrize("x_m", [1e3, -1e3])
def test_a_tip_beyond_the_bounds_is_invalid(x_m: float) -> None:
    tip = fusion().on_pose(msgspec.structs.replace(POSE, position_m=(x_m * 1.5, 0.0, 0.0)))
    assert not tip.valid or abs(tip.x_mm) <= MAX_ABS_MM
