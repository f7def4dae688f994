"""A real NatNet client and server over UDP on 127.0.0.1: handshake, frames in order and without
loss (real Motive bytes among them), an untracked body, garbage counted, keep-alives, multicast."""

from __future__ import annotations

import logging
import socket
import struct
from itertools import count

import pytest

from devices.natnet.client import ClientConfig, NatNetClient
from devices.natnet.convert import pose_from_frame
from devices.natnet.errors import NatNetTimeout
from devices.natnet.frame import FrameOfData
from devices.natnet.frame_parts import RigidBody
from devices.natnet.modeldef import ModelDefinitions, RigidBodyDescription
from devices.natnet.protocol import decode_packet
from devices.natnet.sender import default_server_info
from devices.natnet.server import NatNetServer
from tests.support.testdata import NATNET_FIXTURES

CLOCK_HZ = 3_312_787
GROUP = "239.255.42.99"


def f32(x: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", x))[0])


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def model_definitions() -> ModelDefinitions:
    real = decode_packet((NATNET_FIXTURES / "modeldef_packet_v3.bin").read_bytes())
    assert isinstance(real, ModelDefinitions)
    tree = RigidBodyDescription("FakeTree", 7, -1, (0.0, 0.0, 0.0))
    return ModelDefinitions((*real.descriptions, tree))


def synthetic_frame(number: int, tree_tracked: bool) -> FrameOfData:
    """Values that only float32 can carry exactly: any double rounding would show."""
    quad = RigidBody(
        2,
        (f32(0.1234567), f32(1.4471314), f32(-0.7343040)),
        (f32(-0.0545942), f32(0.5099482), f32(0.0437036), f32(-0.8573577)),
        f32(0.000515),
    )
    tree = RigidBody(
        7,
        (f32(-0.1541316), f32(0.2829448), f32(0.4706643)),
        (0.0, 0.0, 0.0, 1.0),
        0.0,
        params=1 if tree_tracked else 0,
    )
    return FrameOfData(
        number,
        rigid_bodies=(quad, tree),
        timestamp_s=1356.125 + number / 120,
        camera_mid_exposure_ticks=10**12 + number,
        transmit_ticks=10**12 + number + 18_204,
    )


def garbage() -> list[bytes]:
    frame = (NATNET_FIXTURES / "mocapframe_packet_v3.bin").read_bytes()
    negative = bytearray(frame)
    struct.pack_into("<i", negative, 8, -1)
    return [b"", b"\x07", frame[:100], frame + b"junk", struct.pack("<HH", 11, 0), bytes(negative)]


@pytest.mark.parametrize("announced", [True, False], ids=["announced-port", "configured-port"])
def test_unicast_frames_arrive_in_order_and_exact(announced: bool, caplog: pytest.LogCaptureFixture) -> None:
    data_port = free_udp_port()
    info = default_server_info(data_port, clock_hz=CLOCK_HZ)
    raw_frame = (NATNET_FIXTURES / "mocapframe_packet_v3.bin").read_bytes()
    raw_occluded = (NATNET_FIXTURES / "mocapframe_packet_occluded_v3.bin").read_bytes()
    plays: list[bytes | FrameOfData] = [
        raw_frame,
        synthetic_frame(162735, True),
        synthetic_frame(162736, False),
        raw_occluded,
        synthetic_frame(162737, True),
    ]
    expected = [decode_packet(p) if isinstance(p, bytes) else p for p in plays]
    ticks = count(1_000)

    with NatNetServer(info, model_definitions()) as server:
        config = ClientConfig(
            command_port=server.command_port,
            local_address="127.0.0.1",
            data_port=None if announced else data_port,
            keepalive_interval_s=0.05,
        )
        with (
            NatNetClient(config, clock=lambda: next(ticks)) as client,
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as vandal,
        ):
            got_info = client.connect(timeout_s=2.0)
            assert got_info == info and client.data_address == ("127.0.0.1", data_port)
            assert client.body_names() == {2: "RaceQuad", 7: "FakeTree"}
            assert server.wait_for_clients(1)
            caplog.set_level(logging.WARNING, logger="devices.natnet.client")
            for play in plays:
                for junk in garbage():
                    vandal.sendto(junk, ("127.0.0.1", data_port))
                assert (server.send_raw(play) if isinstance(play, bytes) else server.send_frame(play)) == 1
            received = [client.receive_frame(timeout_s=2.0) for _ in plays]
            assert client.receive_frame(timeout_s=0.1) is None
            counters = client.counters
            client.close()
            client.close()  # harmless

    frames = [r.frame for r in received if r is not None]
    assert frames == expected
    stamps = [r.receive_t_ns for r in received if r is not None]
    assert stamps == sorted(stamps) and stamps[0] >= 1_000  # from the injected clock
    assert all(r is not None and r.source[0] == "127.0.0.1" for r in received)

    untracked = pose_from_frame(frames[2], client.body_id("FakeTree"), "FakeTree", t_ns=0)
    assert untracked.valid is False
    tracked = pose_from_frame(frames[1], 2, "RaceQuad", t_ns=0, high_res_clock_hz=CLOCK_HZ)
    assert tracked.valid and tracked.position_m == (f32(0.1234567), f32(1.4471314), f32(-0.7343040))
    assert tracked.latency_ns == 18_204 * 10**9 // CLOCK_HZ
    assert client.rigid_body(frames[0], "RaceQuad") == frames[0].rigid_bodies[0]

    assert counters["frames"] == len(plays)
    n = len(plays)
    assert (counters["truncated"], counters["oversized"], counters["unknown"], counters["malformed"]) == (
        3 * n,
        n,
        n,
        n,
    )
    assert counters["keepalives_sent"] >= 1
    warnings = [r.getMessage() for r in caplog.records if r.name == "devices.natnet.client"]
    assert len(warnings) == 4  # each kind logged once, then only counted
    assert server.counters["requests"] >= 3  # connect, model definitions, keep-alive(s)


def test_connect_times_out_without_a_server() -> None:
    config = ClientConfig(command_port=free_udp_port(), local_address="127.0.0.1")
    with NatNetClient(config) as client, pytest.raises(NatNetTimeout, match="no NAT_SERVERINFO"):
        client.connect(timeout_s=0.2)


def multicast_loopback_fault() -> str | None:
    """Why this host cannot loop IPv4 multicast back over 127.0.0.1, or ``None`` if it can.

    Plain sockets only, none of the code under test: a bug there must fail the test, not skip it.
    """
    with (
        socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as receiver,
        socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender,
    ):
        try:
            receiver.bind(("", 0))
            membership = socket.inet_aton(GROUP) + socket.inet_aton("127.0.0.1")
            receiver.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
            sender.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton("127.0.0.1"))
            sender.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
            receiver.settimeout(0.5)
            sender.sendto(b"probe", (GROUP, receiver.getsockname()[1]))
            got = receiver.recv(16)
        except OSError as err:
            return f"{type(err).__name__}: {err}"
        return None if got == b"probe" else f"received {got!r} instead of b'probe'"


def test_multicast_frames_reach_a_group_member() -> None:
    fault = multicast_loopback_fault()
    if fault is not None:
        pytest.skip(f"IPv4 multicast to {GROUP} over 127.0.0.1 does not loop back on this host ({fault})")
    data_port = free_udp_port()
    info = default_server_info(data_port, clock_hz=CLOCK_HZ, multicast=True, group=GROUP)
    raw_frame = (NATNET_FIXTURES / "mocapframe_packet_v3.bin").read_bytes()
    with NatNetServer(info, model_definitions(), multicast_interface="127.0.0.1") as server:
        config = ClientConfig(
            command_port=server.command_port,
            local_address="127.0.0.1",
            multicast=True,
            multicast_interface="127.0.0.1",
        )
        with NatNetClient(config) as client:
            client.connect(timeout_s=2.0)
            server.send_raw(raw_frame)
            server.send_frame(synthetic_frame(5, False))
            first, second = client.receive_frame(2.0), client.receive_frame(2.0)
            assert client.counters["keepalives_sent"] == 0  # multicast clients need none
    assert first is not None and first.frame == decode_packet(raw_frame)
    assert second is not None and second.frame == synthetic_frame(5, False)
