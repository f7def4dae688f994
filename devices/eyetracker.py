"""The eye-tracker role: the gaze ray in the tracker's own frame at the tracker's rate.

Backends: ``simulated`` (the simulated participant's eyes seen by a tracker with realistic faults),
``tobii`` (Tobii Pro SDK, optional), ``mouse`` (the pointer is the gaze), ``replay``.
"""

from __future__ import annotations

import numpy as np

from devices.backends import Backend, BackendError, pick
from runtime import keys
from runtime.bus import Bus
from runtime.clock import Ticker
from runtime.config import robot_geometry, screen_geometry
from runtime.messages import SessionControl
from runtime.role import RoleContext


def run_simulated(ctx: RoleContext, bus: Bus) -> int:
    from devices.participant.model import load_population
    from devices.participant.tracks import GazeTrack, TipTrack
    from devices.simulated import (
        EYETRACKER_DEVICE_OFFSET_NS,
        SimulatedEyeTracker,
        SimulatedMocap,
        eyetracker_seed,
        mocap_seed,
        simulated_gaze_ray,
    )

    cfg = ctx.config.roles.eyetracker
    participant = ctx.config.roles.participant
    assert cfg is not None
    if participant is None:
        raise BackendError("eyetracker: the simulated backend needs the participant role")
    seed = participant.seed
    faults = load_population(participant.profile).draw_for(seed).tracker_faults()
    screen, robot = screen_geometry(ctx.config), robot_geometry(ctx.config)
    gaze, tip = GazeTrack(), TipTrack()
    mocap = SimulatedMocap(screen, robot, seed=mocap_seed(seed))
    tracker = SimulatedEyeTracker(
        screen, robot, participant.eye_position_mm, faults, seed=eyetracker_seed(seed)
    )
    bus.subscribe(keys.PARTICIPANT_GAZE, gaze.add)
    bus.subscribe(keys.PARTICIPANT_TIP, tip.add)
    pub = bus.publisher(keys.EYETRACKER_GAZE)
    bus.set_state("ready")
    ticker = Ticker(ctx.clock, cfg.rate_hz)
    while not ctx.stop.is_set():
        for control in drain(ctx):
            if control.command == "start_trial":
                tracker.start_trial(control.trial, control.t_ns)  # a new calibration, a new offset
        # those due since the last wake, as one batch, computed at once (see the OptiTrack's)
        ticks = ticker.wait_many()
        t_ns = np.asarray(ticks, dtype=np.int64)
        rotations, translations = mocap.true_poses_many(tip, t_ns)
        origins, directions, valid, pupils = tracker.sample_many(gaze, rotations, translations, t_ns)
        rays = []
        for t, origin, direction, ok, pupil in zip(
            ticks, origins.tolist(), directions.tolist(), valid.tolist(), pupils.tolist(), strict=True
        ):
            if not ok:
                bus.count("invalid_samples")
                rays.append(simulated_gaze_ray(t, None, None, False, None, EYETRACKER_DEVICE_OFFSET_NS))
            else:
                rays.append(
                    simulated_gaze_ray(
                        t, tuple(origin), tuple(direction), True, pupil, EYETRACKER_DEVICE_OFFSET_NS
                    )
                )
        pub.publish_many(rays)
    return 0


def drain(ctx: RoleContext) -> list[SessionControl]:
    return ctx.controls.take()


def run_tobii(ctx: RoleContext, bus: Bus) -> int:
    from devices.tobii import run_tobii as run

    return run(ctx, bus)


def run_mouse(ctx: RoleContext, bus: Bus) -> int:
    from devices.manual import run_mouse_gaze

    return run_mouse_gaze(ctx, bus)


def run_replay(ctx: RoleContext, bus: Bus) -> int:
    from devices.replay import replay_stream

    return replay_stream(ctx, bus, keys.EYETRACKER_GAZE)


BACKENDS: dict[str, Backend] = {
    "simulated": run_simulated,
    "tobii": run_tobii,
    "mouse": run_mouse,
    "replay": run_replay,
}


def main(ctx: RoleContext) -> int:
    cfg = ctx.config.roles.eyetracker
    assert cfg is not None
    backend = pick("eyetracker", BACKENDS, cfg.backend)
    with ctx.open_bus() as bus:
        return backend(ctx, bus)
