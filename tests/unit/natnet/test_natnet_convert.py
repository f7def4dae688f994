"""FrameOfData → runtime.messages.RigidBodyPose."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import pytest

from devices.natnet.convert import latency_ns, pose_from_frame
from devices.natnet.errors import MalformedPacket, MissingRigidBody
from devices.natnet.frame import FrameOfData
from devices.natnet.protocol import decode_packet
from runtime.messages import RigidBodyPose, decode, encode

CLOCK_HZ = 3_312_787


@pytest.fixture
def frame(packet: Callable[[str], bytes]) -> FrameOfData:
    decoded = decode_packet(packet("mocapframe_packet_v3.bin"))
    assert isinstance(decoded, FrameOfData)
    return decoded


def test_pose_from_fixture_frame(frame: FrameOfData) -> None:
    pose = pose_from_frame(frame, 2, "RaceQuad", t_ns=123, seq=4, high_res_clock_hz=CLOCK_HZ)
    body = frame.rigid_bodies[0]
    assert (pose.t_ns, pose.seq, pose.frame_number) == (123, 4, 162734)
    assert (pose.body_id, pose.body_name) == (2, "RaceQuad")
    assert pose.device_t_ns == 1_356_116_666_667  # 1356.1166666... s, rounded to the nanosecond
    assert pose.position_m == body.position_m and all(type(v) is float for v in pose.position_m)
    assert pose.orientation_xyzw == body.orientation_xyzw
    assert pose.mean_error_m == body.mean_error_m
    assert pose.valid is True
    assert pose.latency_ns == 18_204 * 10**9 // CLOCK_HZ == 5_495_071  # 5.50 ms
    assert not pose.replayed


def test_pose_survives_the_json_wire_exactly(frame: FrameOfData) -> None:
    pose = pose_from_frame(frame, 2, "RaceQuad", t_ns=0, high_res_clock_hz=CLOCK_HZ)
    assert decode(encode(pose), RigidBodyPose) == pose


def test_untracked_body_is_invalid(frame: FrameOfData) -> None:
    lost = dataclasses.replace(frame, rigid_bodies=(dataclasses.replace(frame.rigid_bodies[0], params=0),))
    assert pose_from_frame(lost, 2, "RaceQuad", t_ns=0).valid is False


def test_latency_unknown_without_clock_or_ticks(frame: FrameOfData) -> None:
    assert pose_from_frame(frame, 2, "RaceQuad", t_ns=0).latency_ns is None
    assert latency_ns(dataclasses.replace(frame, camera_mid_exposure_ticks=0), CLOCK_HZ) is None
    assert latency_ns(dataclasses.replace(frame, transmit_ticks=0), CLOCK_HZ) is None


def test_missing_body_names_the_bodies_present(frame: FrameOfData) -> None:
    with pytest.raises(MissingRigidBody, match=r"frame 162734 has no rigid body 9 \(has \[2\]\)"):
        pose_from_frame(frame, 9, "robot", t_ns=0)


def test_non_finite_pose_is_rejected(frame: FrameOfData) -> None:
    bad = dataclasses.replace(frame, timestamp_s=float("nan"))
    with pytest.raises(MalformedPacket, match="non-finite"):
        pose_from_frame(bad, 2, "RaceQuad", t_ns=0)
