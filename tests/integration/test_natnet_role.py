"""The OptiTrack role over NatNet as a black box: `blockcopy run configs/natnet-only.yaml` against a
fake Motive made of raw UDP sockets that answers with real Motive bytes, then streams real and
built frames. Every frame sent must come out of the recording as exactly one pose, in order, with
the float32 values of the packet; and the simulated backend's NatNet transport runs a whole trial."""

from __future__ import annotations

import os
import socket
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from devices.natnet.frame import FrameOfData
from devices.natnet.frame_parts import RigidBody
from devices.natnet.protocol import decode_packet, encode_packet, peek_message_id
from runtime.messages import GameEvent, RigidBodyPose
from runtime.recording import read_messages
from tests.support.testdata import NATNET_FIXTURES

REPO = Path(__file__).resolve().parents[1].parent
CLOCK_HZ = 3_312_787  # the fixture server's high-resolution clock
BODY_ID, BODY_NAME = 2, "RaceQuad"  # the fixture model definitions' rigid body
pytestmark = pytest.mark.slow


def f32(x: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", x))[0])


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@dataclass
class FakeMotive:
    """Answers NAT_CONNECT and NAT_REQUEST_MODELDEF with the fixture packets, ignores the rest."""

    sock: socket.socket = field(default_factory=lambda: socket.socket(socket.AF_INET, socket.SOCK_DGRAM))
    connected: threading.Event = field(default_factory=threading.Event)
    requests: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    @property
    def command_port(self) -> int:
        return int(self.sock.getsockname()[1])

    def _serve(self) -> None:
        answers = {0: "serverinfo_packet_v3.bin", 4: "modeldef_packet_v3.bin"}
        while not self._stop.is_set():
            try:
                data, source = self.sock.recvfrom(65535)
            except TimeoutError:
                continue
            message_id = peek_message_id(data)
            self.requests.append(message_id)
            if message_id in answers:
                self.sock.sendto((NATNET_FIXTURES / answers[message_id]).read_bytes(), source)
            if message_id == 4:
                self.connected.set()

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.sock.close()


@pytest.fixture
def motive() -> Iterator[FakeMotive]:
    fake = FakeMotive()
    yield fake
    fake.close()


def built_frame(number: int, tracked: bool) -> bytes:
    """Values only float32 carries exactly (any rounding through a decimal or a double shows)."""
    k = number % 7
    body = RigidBody(
        BODY_ID,
        (f32(0.1234567 + k / 1000), f32(1.4471314), f32(-0.7343040 - k / 3000)),
        (f32(-0.0545942), f32(0.5099482), f32(0.0437036), f32(-0.8573577)),
        f32(0.000515),
        params=1 if tracked else 0,
    )
    other = RigidBody(9, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0, 1.0))
    frame = FrameOfData(
        number,
        rigid_bodies=(other, body),
        timestamp_s=1356.125 + number / 120,
        camera_mid_exposure_ticks=10**12 + number,
        transmit_ticks=10**12 + number + 18_204,
    )
    return encode_packet(frame)


def stream() -> list[bytes]:
    """What the fake sends: the real fixture frames among built ones, tracked and untracked, and
    one frame that does not carry the body at all (the occluded fixture: body 7 only)."""
    real = (NATNET_FIXTURES / "mocapframe_packet_v3.bin").read_bytes()
    other_body = (NATNET_FIXTURES / "mocapframe_packet_occluded_v3.bin").read_bytes()
    built = [built_frame(162735 + i, tracked=i % 3 != 1) for i in range(24)]
    return [real, *built[:12], other_body, *built[12:], real]


def expected_pose(packet: bytes) -> tuple[object, ...]:
    frame = decode_packet(packet)
    assert isinstance(frame, FrameOfData)
    body = frame.rigid_body(BODY_ID)
    if body is None:  # published as an invalid pose at the origin, never dropped
        return (frame.frame_number, False, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), 0.0)
    return (
        frame.frame_number,
        body.tracking_valid,
        body.position_m,
        body.orientation_xyzw,
        body.mean_error_m,
    )


def recorded_pose(pose: RigidBodyPose) -> tuple[object, ...]:
    return (pose.frame_number, pose.valid, pose.position_m, pose.orientation_xyzw, pose.mean_error_m)


def recorded_poses(directory: Path) -> list[RigidBodyPose]:
    (recording,) = directory.rglob("*.mcap")
    return [
        m.message
        for m in read_messages(recording)
        if m.key.endswith("/optitrack/pose") and isinstance(m.message, RigidBodyPose)
    ]


def blockcopy(args: list[str]) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "blockcopy.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
        env=dict(os.environ),
    )


def wait_for(predicate: object, timeout_s: float, what: str) -> None:
    assert callable(predicate)
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


@pytest.mark.parametrize("rigid_body", [str(BODY_ID), BODY_NAME], ids=["by-id", "by-name"])
def test_every_frame_becomes_one_exact_pose(motive: FakeMotive, tmp_path: Path, rigid_body: str) -> None:
    data_port = free_udp_port()
    proc = blockcopy(
        [
            "run",
            "configs/natnet-only.yaml",
            "--out",
            str(tmp_path),
            "--no-view",
            "--set",
            f"roles.optitrack.natnet.command_port={motive.command_port}",
            "--set",
            f"roles.optitrack.natnet.data_port={data_port}",
            "--set",
            f"roles.optitrack.rigid_body={rigid_body}",
            "--set",
            "session.duration_s=2.5",
        ]
    )
    try:
        wait_for(motive.connected.is_set, 30, "the role to connect")
        wait_for(lambda: any(tmp_path.rglob("*.mcap")), 30, "the recorder's trial file")
        time.sleep(0.3)  # the launcher's start_trial follows the file
        packets = stream()
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as out:
            for i, packet in enumerate(packets):
                out.sendto(packet, ("127.0.0.1", data_port))
                if i == 5:
                    out.sendto(packet[:40], ("127.0.0.1", data_port))  # truncated: counted, no pose
                time.sleep(0.005)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, stderr[-3000:]
    poses = recorded_poses(tmp_path)

    assert [recorded_pose(p) for p in poses] == [expected_pose(p) for p in packets]
    assert [p.seq for p in poses] == list(range(poses[0].seq, poses[0].seq + len(packets)))
    assert all(np.float32(v) == v for p in poses for v in (*p.position_m, *p.orientation_xyzw))
    assert {(p.body_id, p.body_name) for p in poses} == {(BODY_ID, BODY_NAME)}
    real = decode_packet(packets[0])
    assert isinstance(real, FrameOfData)
    assert poses[0].device_t_ns == round(real.timestamp_s * 1e9) == poses[-1].device_t_ns
    assert poses[0].latency_ns == (1416497748722 - 1416497730518) * 10**9 // CLOCK_HZ
    assert poses[1].latency_ns == 18_204 * 10**9 // CLOCK_HZ
    stamps = [p.t_ns for p in poses]
    assert stamps == sorted(stamps) and stamps[0] > 0
    assert motive.requests[:2] == [0, 4]  # connect, then the model definitions


def test_simulated_trial_through_natnet(tmp_path: Path) -> None:
    # The whole system with the poses through NatNet; a fixed 40 session-seconds (4 s at the
    # config's time scale) instead of the game's full trial keeps this file fast.
    proc = blockcopy(
        [
            "run",
            "configs/ci-natnet.yaml",
            "--out",
            str(tmp_path),
            "--no-view",
            "--set",
            "session.duration_s=40",
        ]
    )
    try:
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, stderr[-3000:]
    poses = recorded_poses(tmp_path)
    assert len(poses) > 1000 and all(p.valid for p in poses)
    assert all(np.float32(v) == v for p in poses for v in (*p.position_m, *p.orientation_xyzw))
    assert [p.seq for p in poses] == list(range(poses[0].seq, poses[0].seq + len(poses)))
    assert [p.frame_number - poses[0].frame_number for p in poses] == list(range(len(poses)))
    assert {(p.body_id, p.body_name) for p in poses} == {(1, "robot")}
    (recording,) = tmp_path.rglob("*.mcap")
    events = [m.message for m in read_messages(recording) if isinstance(m.message, GameEvent)]
    assert any(e.kind == "place" for e in events)  # the tip from those poses played the game
