"""The OptiTrack role: the robot's rigid-body pose at the motion-capture rate.

Backends: ``simulated`` (the simulated participant's hand, optionally sent through real NatNet UDP
to our own client with ``transport: natnet``), ``natnet`` (Motive), ``replay`` (a recording).
"""

from __future__ import annotations

import numpy as np

from devices.backends import Backend, pick
from runtime import keys
from runtime.bus import Bus
from runtime.clock import Ticker
from runtime.config import robot_geometry, screen_geometry
from runtime.role import RoleContext


def run_simulated(ctx: RoleContext, bus: Bus) -> int:
    from devices.participant.tracks import TipTrack
    from devices.simulated import MOCAP_DEVICE_OFFSET_NS, SimulatedMocap, mocap_seed, simulated_pose

    cfg = ctx.config.roles.optitrack
    assert cfg is not None
    track = TipTrack()
    mocap = SimulatedMocap(
        screen_geometry(ctx.config), robot_geometry(ctx.config), seed=mocap_seed(participant_seed(ctx))
    )
    bus.subscribe(keys.PARTICIPANT_TIP, track.add)
    if cfg.transport == "natnet":
        from devices.natnet_backend import run_loopback

        return run_loopback(ctx, bus, lambda t: mocap.sample(track, t), MOCAP_DEVICE_OFFSET_NS)
    pub = bus.publisher(keys.OPTITRACK_POSE)
    name = str(cfg.rigid_body)
    body_id = cfg.rigid_body if isinstance(cfg.rigid_body, int) else 1
    bus.set_state("ready")
    ticker = Ticker(ctx.clock, cfg.rate_hz)
    frame = 0
    while not ctx.stop.is_set():
        # those due since the last wake, as one batch, computed at once (at 20x one tick at a
        # time cost a third of a core: a loaded machine then fell seconds behind)
        ticks = ticker.wait_many()
        positions, orientations, valid = mocap.sample_many(track, np.asarray(ticks, dtype=np.int64))
        poses = [
            simulated_pose(t, frame + i, body_id, name, tuple(p), tuple(o), v, MOCAP_DEVICE_OFFSET_NS)
            for i, (t, p, o, v) in enumerate(
                zip(ticks, positions.tolist(), orientations.tolist(), valid.tolist(), strict=True)
            )
        ]
        frame += len(ticks)
        pub.publish_many(poses)
    return 0


def participant_seed(ctx: RoleContext) -> int:
    p = ctx.config.roles.participant
    return p.seed if p is not None else 0


def run_natnet(ctx: RoleContext, bus: Bus) -> int:
    from devices.natnet_backend import run_natnet_client

    return run_natnet_client(ctx, bus)


def run_mouse(ctx: RoleContext, bus: Bus) -> int:
    from devices.manual import run_mouse_tip

    return run_mouse_tip(ctx, bus)


def run_replay(ctx: RoleContext, bus: Bus) -> int:
    from devices.replay import replay_stream

    return replay_stream(ctx, bus, keys.OPTITRACK_POSE)


BACKENDS: dict[str, Backend] = {
    "simulated": run_simulated,
    "natnet": run_natnet,
    "mouse": run_mouse,
    "replay": run_replay,
}


def main(ctx: RoleContext) -> int:
    cfg = ctx.config.roles.optitrack
    assert cfg is not None
    backend = pick("optitrack", BACKENDS, cfg.backend)
    with ctx.open_bus() as bus:
        return backend(ctx, bus)
