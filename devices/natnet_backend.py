"""The OptiTrack role over NatNet: every frame Motive sends becomes one ``RigidBodyPose``.

:func:`run_natnet_client` is the ``natnet`` backend (a real Motive). :func:`run_loopback` is the
simulated backend's ``transport: natnet``: our own :class:`NatNetServer` on 127.0.0.1 streams the
simulated frames to a client in the same process, so the published poses went through real NatNet
bytes and real UDP. Both publish with the same code (:class:`PosePublisher`).

Every received frame is published, never dropped: a body that Motive does not track in the frame
(or that the frame does not carry at all) gives a pose with ``valid: false``. The role becomes
``ready`` once the server answered and the configured rigid body was found in its model
definitions; until then it retries, and the launcher's ``session.startup_timeout_s`` bounds the wait.
"""

from __future__ import annotations

import logging
import socket
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace

from devices.natnet.client import ClientConfig, NatNetClient, ReceivedFrame
from devices.natnet.convert import latency_ns, pose_from_frame
from devices.natnet.errors import MalformedPacket, MissingRigidBody, NatNetError, NatNetTimeout
from devices.natnet.frame import FrameOfData
from devices.natnet.frame_parts import TRACKING_VALID, RigidBody
from devices.natnet.modeldef import ModelDefinitions, RigidBodyDescription
from devices.natnet.sender import default_server_info
from devices.natnet.server import NatNetServer
from runtime import keys
from runtime.bus import Bus
from runtime.clock import Ticker
from runtime.config import NatNetSection
from runtime.messages import Quat, RigidBodyPose, Vec3
from runtime.role import RoleContext

log = logging.getLogger(__name__)

#: Real seconds to wait for each answer of the handshake before trying again.
CONNECT_TIMEOUT_S = 1.0
#: Real seconds the receive loop waits for a frame before it looks at the stop signal again.
RECEIVE_TIMEOUT_S = 0.1
#: Real seconds without a frame after which the role warns that the stream stopped.
SILENCE_WARNING_S = 2.0
#: The simulated server's high-resolution clock.
SIM_CLOCK_HZ = 10_000_000

IDENTITY_XYZW: Quat = (0.0, 0.0, 0.0, 1.0)

#: The simulated mocap: session time → ``(position_m, orientation_xyzw, valid)``.
SampleFn = Callable[[int], tuple[Vec3, Quat, bool]]


@dataclass(frozen=True)
class TrackedBody:
    """The rigid body the role publishes: its streaming id and its name."""

    id: int
    name: str


def client_config(section: NatNetSection) -> ClientConfig:
    """The NatNet client settings of a config's ``natnet:`` section.

    Unicast: frames arrive on ``local_address:data_port`` (0: any free port; frames that Motive
    sends to the command socket are accepted too). Multicast: the group's port is ``data_port``,
    or the one the server announces when ``data_port`` is 0.
    """
    multicast = section.mode == "multicast"
    if multicast:
        return ClientConfig(
            server_address=section.server,
            command_port=section.command_port,
            local_address=section.interface,
            data_port=section.data_port or None,
            multicast=True,
            multicast_group=section.multicast_group,
            multicast_interface=section.interface,
            keepalive_interval_s=section.keepalive_s,
        )
    return ClientConfig(
        server_address=section.server,
        command_port=section.command_port,
        local_address=section.local_address,
        data_port=section.data_port,
        keepalive_interval_s=section.keepalive_s,
    )


def resolve_body(client: NatNetClient, key: int | str) -> TrackedBody:
    """The configured body (streaming id or name) in the client's model definitions.

    Raises :class:`MissingRigidBody`, listing the bodies the server has, if it is not there.
    """
    names = client.body_names()
    if isinstance(key, str):
        return TrackedBody(client.body_id(key), key)
    if key not in names:
        have = ", ".join(f"{i} {n!r}" for i, n in sorted(names.items())) or "none"
        raise MissingRigidBody(f"no rigid body with id {key} in the model definitions (have {have})")
    return TrackedBody(key, names[key])


def connect(client: NatNetClient, ctx: RoleContext, bus: Bus) -> bool:
    """Connect (handshake and model definitions), retrying until it works or the role stops."""
    where = f"{client.config.server_address}:{client.config.command_port}"
    attempts = 0
    while not ctx.stop.is_set():
        try:
            info = client.connect(CONNECT_TIMEOUT_S)
        except (NatNetTimeout, OSError) as err:
            attempts += 1
            bus.count("natnet_connect_retries")
            if attempts == 1 or attempts % 30 == 0:
                log.warning("no NatNet server at %s yet (%s); retrying (attempt %d)", where, err, attempts)
            bus.set_state("starting", f"waiting for Motive at {where}")
            if isinstance(err, OSError):
                ctx.wait_stop(CONNECT_TIMEOUT_S)
            continue
        log.info(
            "connected to %s %s at %s: NatNet %s, data port %s, bodies %s",
            info.app_name,
            info.app_version,
            where,
            info.natnet_version,
            client.data_address,
            client.body_names(),
        )
        return True
    return False


def absent_pose(frame: FrameOfData, body: TrackedBody, t_ns: int, clock_hz: int | None) -> RigidBodyPose:
    """The pose published for a frame that has no usable pose of the body: ``valid`` false."""
    device_t_ns = round(frame.timestamp_s * 1e9) if abs(frame.timestamp_s) < 1e9 else 0
    return RigidBodyPose(
        t_ns=t_ns,
        device_t_ns=device_t_ns,
        frame_number=frame.frame_number,
        body_id=body.id,
        body_name=body.name,
        position_m=(0.0, 0.0, 0.0),
        orientation_xyzw=IDENTITY_XYZW,
        mean_error_m=0.0,
        valid=False,
        latency_ns=latency_ns(frame, clock_hz),
    )


class PosePublisher:
    """Publishes one pose per received frame, and mirrors the client's counters on the bus.

    Bus counters (in ``@status``): ``natnet_<kind>`` for the client's own (``frames``,
    ``truncated``, ``malformed``, …), ``body_untracked``, ``body_absent``, ``body_non_finite``.
    """

    def __init__(self, bus: Bus, body: TrackedBody, clock_hz: int | None):
        self._bus, self._body, self._clock_hz = bus, body, clock_hz
        self._pub = bus.publisher(keys.OPTITRACK_POSE)
        self._mirrored: dict[str, int] = {}

    def publish(self, received: ReceivedFrame) -> RigidBodyPose:
        return self._pub.publish(self.pose(received))

    def publish_many(self, received: list[ReceivedFrame]) -> list[RigidBodyPose]:
        """The poses of frames received together, as one batch on the bus."""
        return self._pub.publish_many([self.pose(r) for r in received])

    def pose(self, received: ReceivedFrame) -> RigidBodyPose:
        frame, body, t_ns = received.frame, self._body, received.receive_t_ns
        try:
            pose = pose_from_frame(frame, body.id, body.name, t_ns, high_res_clock_hz=self._clock_hz)
        except MissingRigidBody as err:
            self._bus.fault("body_absent", f"optitrack: {err}")
            pose = absent_pose(frame, body, t_ns, self._clock_hz)
        except MalformedPacket as err:
            self._bus.fault("body_non_finite", f"optitrack: {err}")
            pose = absent_pose(frame, body, t_ns, self._clock_hz)
        else:
            if not pose.valid:
                self._bus.count("body_untracked")
        return pose

    def mirror_counters(self, counters: dict[str, int]) -> None:
        for name, value in counters.items():
            delta = value - self._mirrored.get(name, 0)
            if delta:
                self._bus.count(f"natnet_{name}", delta)
        self._mirrored = counters


#: Frames already received that are published together (the bus's batch, at most 256).
MAX_FRAMES_AT_ONCE = 64


def stream_poses(ctx: RoleContext, bus: Bus, client: NatNetClient, body: TrackedBody) -> int:
    """Publish every frame the client receives until the role is told to stop."""
    clock_hz = client.server_info.high_res_clock_hz if client.server_info else None
    publisher = PosePublisher(bus, body, clock_hz)
    silent_s, warned = 0.0, False
    while not ctx.stop.is_set():
        received = client.receive_frame(RECEIVE_TIMEOUT_S)
        publisher.mirror_counters(client.counters)
        if received is not None:
            # with the frames already waiting (a fast replay, or a loaded machine that ran this
            # late): one batch on the bus, no frame held back for one to come
            frames = [received]
            while len(frames) < MAX_FRAMES_AT_ONCE and (more := client.receive_frame(0.0)) is not None:
                frames.append(more)
            publisher.publish_many(frames)
            if warned:
                log.info("NatNet frames are arriving again")
            silent_s, warned = 0.0, False
            continue
        silent_s += RECEIVE_TIMEOUT_S
        if silent_s >= SILENCE_WARNING_S and not warned:
            warned = True
            bus.count("natnet_silences")
            log.warning("no NatNet frame for %.0f s (is Motive streaming?)", silent_s)
    publisher.mirror_counters(client.counters)
    return 0


def _fail(bus: Bus, err: Exception) -> int:
    log.error("optitrack: %s", err)
    bus.set_state("failed", str(err))
    return 1


def run_natnet_client(ctx: RoleContext, bus: Bus) -> int:
    """The ``natnet`` backend: connect to Motive and publish the configured body's pose."""
    cfg = ctx.config.roles.optitrack
    assert cfg is not None
    with NatNetClient(client_config(cfg.natnet), clock=ctx.clock.now_ns) as client:
        if not connect(client, ctx, bus):
            return 0
        try:
            body = resolve_body(client, cfg.rigid_body)
        except NatNetError as err:
            return _fail(bus, err)
        bus.set_state("ready", f"NatNet {client.version}, body {body.id} {body.name!r}")
        return stream_poses(ctx, bus, client, body)


# --- simulated frames through real NatNet ------------------------------------------------------


def simulated_body(key: int | str) -> TrackedBody:
    """The simulated server's one body: the ``direct`` transport's id and name for the same key."""
    return TrackedBody(key if isinstance(key, int) else 1, str(key))


def simulated_frame(
    number: int, body: TrackedBody, sample: tuple[Vec3, Quat, bool], device_t_ns: int, transmit_t_ns: int
) -> FrameOfData:
    """One frame carrying ``body``; the ticks put mid-exposure at ``device_t_ns``."""
    position, orientation, valid = sample
    rigid = RigidBody(
        body.id, position, orientation, 0.0002 if valid else 0.0, params=TRACKING_VALID if valid else 0
    )
    ticks_per_ns = SIM_CLOCK_HZ / 1e9
    return FrameOfData(
        number,
        rigid_bodies=(rigid,),
        timestamp_s=device_t_ns / 1e9,
        camera_mid_exposure_ticks=int(device_t_ns * ticks_per_ns),
        camera_data_received_ticks=int(transmit_t_ns * ticks_per_ns),
        transmit_ticks=int(transmit_t_ns * ticks_per_ns),
    )


def _free_udp_port(host: str) -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind((host, 0))
        return int(probe.getsockname()[1])


def _send_frames(
    ctx: RoleContext,
    server: NatNetServer,
    body: TrackedBody,
    sample: SampleFn,
    device_offset_ns: int,
    rate_hz: float,
    done: threading.Event,
) -> None:
    # Only ``done`` ends this thread: checking ``ctx.stop`` here would mark the role's main loop
    # alive (the launcher's hang detection) even if it had stopped.
    ticker = Ticker(ctx.clock, rate_hz)
    number = 0
    while not done.is_set():
        t = ticker.wait()
        transmit = ctx.clock.now_ns() + device_offset_ns
        server.send_frame(simulated_frame(number, body, sample(t), t + device_offset_ns, transmit))
        number += 1


def run_loopback(ctx: RoleContext, bus: Bus, sample: SampleFn, device_offset_ns: int) -> int:
    """Simulated mocap through NatNet: a server thread sends ``sample`` at ``rate_hz``, and the
    role publishes what its client receives (so every value went through float32 on the wire)."""
    cfg = ctx.config.roles.optitrack
    assert cfg is not None
    body = simulated_body(cfg.rigid_body)
    host = "127.0.0.1"
    data_port = _free_udp_port(host)  # the server streams to the port it announces
    info = default_server_info(data_port, clock_hz=SIM_CLOCK_HZ)
    models = ModelDefinitions((RigidBodyDescription(body.name, body.id, -1, (0.0, 0.0, 0.0)),))
    done = threading.Event()
    with NatNetServer(info, models, host=host) as server:
        config = replace(
            client_config(cfg.natnet),
            server_address=host,
            command_port=server.command_port,
            local_address=host,
            data_port=data_port,
            multicast=False,
        )
        with NatNetClient(config, clock=ctx.clock.now_ns) as client:
            if not connect(client, ctx, bus):
                return 0
            resolved = resolve_body(client, cfg.rigid_body)
            sender = threading.Thread(
                target=_send_frames,
                name="natnet-sim-sender",
                daemon=True,
                args=(ctx, server, body, sample, device_offset_ns, cfg.rate_hz, done),
            )
            bus.set_state("ready", f"simulated NatNet {client.version} on {host}:{server.command_port}")
            sender.start()
            try:
                return stream_poses(ctx, bus, client, resolved)
            finally:
                done.set()
                sender.join()
