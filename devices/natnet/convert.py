"""From NatNet records to the runtime's wire messages."""

from __future__ import annotations

import math

from devices.natnet.errors import MalformedPacket, MissingRigidBody
from devices.natnet.frame import FrameOfData
from runtime.messages import RigidBodyPose


def latency_ns(frame: FrameOfData, high_res_clock_hz: int | None) -> int | None:
    """Motive's system latency: camera mid-exposure to transmit, in nanoseconds.

    ``None`` when the clock frequency is unknown (NatNet 2) or the ticks are missing or reversed.
    Integer arithmetic, so no precision is lost on tick counts above 2**53.
    """
    ticks = frame.transmit_ticks - frame.camera_mid_exposure_ticks
    if not high_res_clock_hz or frame.camera_mid_exposure_ticks == 0 or ticks < 0:
        return None
    return ticks * 1_000_000_000 // high_res_clock_hz


def pose_from_frame(
    frame: FrameOfData,
    body_id: int,
    body_name: str,
    t_ns: int,
    seq: int = 0,
    *,
    high_res_clock_hz: int | None = None,
    replayed: bool = False,
) -> RigidBodyPose:
    """The :class:`RigidBodyPose` of body ``body_id`` in ``frame``.

    ``t_ns`` is the session time at which the frame was received; ``device_t_ns`` is Motive's
    frame timestamp (seconds since Motive started) in nanoseconds. Raises
    :class:`MissingRigidBody` if the frame does not carry the body and :class:`MalformedPacket`
    if its timestamp or pose is not finite.
    """
    body = frame.rigid_body(body_id)
    if body is None:
        carried = sorted(b.id for b in frame.rigid_bodies)
        raise MissingRigidBody(f"frame {frame.frame_number} has no rigid body {body_id} (has {carried})")
    values = (frame.timestamp_s, *body.position_m, *body.orientation_xyzw, body.mean_error_m)
    if not all(math.isfinite(v) for v in values):
        # JSON has no NaN, and a pose with one is no pose: reject it like any other bad packet.
        raise MalformedPacket(f"frame {frame.frame_number}, body {body_id}: non-finite value in {values}")
    x, y, z = body.position_m
    qx, qy, qz, qw = body.orientation_xyzw
    return RigidBodyPose(
        t_ns=t_ns,
        seq=seq,
        device_t_ns=round(frame.timestamp_s * 1e9),
        frame_number=frame.frame_number,
        body_id=body.id,
        body_name=body_name,
        position_m=(float(x), float(y), float(z)),
        orientation_xyzw=(float(qx), float(qy), float(qz), float(qw)),
        mean_error_m=float(body.mean_error_m),
        valid=body.tracking_valid,
        latency_ns=latency_ns(frame, high_res_clock_hz),
        replayed=replayed,
    )
