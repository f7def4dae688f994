"""A subscriber on a real zenoh peer gets only messages it can use: malformed, out-of-range and
far-future samples are each counted under their own name and never reach the handler."""

from __future__ import annotations

import time
from collections.abc import Iterator

import msgspec
import pytest
import zenoh

from runtime.bus import Bus, BusSettings, zenoh_config
from runtime.clock import SessionClock
from runtime.messages import MAX_AHEAD_NS, RigidBodyPose, encode
from tests.support.roles import free_port, wait_for
from tests.support.samples import sample_message

KEY = "bc/bustest/optitrack/pose"


@pytest.fixture
def peers() -> Iterator[tuple[zenoh.Session, Bus, list[RigidBodyPose]]]:
    """A plain zenoh peer (the sender) and a role's bus subscribed to ``KEY``."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    clock = SessionClock(time.time_ns() - 10**9)
    bus = Bus(BusSettings("bustest", (endpoint,)), "fusion", clock, serve_clock=True)
    with zenoh.open(zenoh_config("peer", [endpoint], [])) as sender, bus:
        received: list[RigidBodyPose] = []
        bus.subscribe_key(KEY, RigidBodyPose, received.append)
        time.sleep(0.3)  # the subscription reaches the sender
        yield sender, bus, received


def test_each_kind_of_bad_sample_is_counted_under_its_name(
    peers: tuple[zenoh.Session, Bus, list[RigidBodyPose]],
) -> None:
    sender, bus, received = peers
    pose = sample_message(RigidBodyPose)
    now = bus.clock.now_ns()
    assert isinstance(pose, RigidBodyPose)
    bad = {
        "rejected": [b"{", encode(sample_message(type(pose)))[:-1]],
        "rejected_out_of_range": [
            encode(msgspec.structs.replace(pose, seq=2**32)),
            encode(msgspec.structs.replace(pose, t_ns=-1)),
            encode(msgspec.structs.replace(pose, position_m=(1e308, 0.0, 0.0))),
            encode(msgspec.structs.replace(pose, orientation_xyzw=(0.0, 0.0, 0.0, 0.0))),
        ],
        "rejected_future": [encode(msgspec.structs.replace(pose, t_ns=now + 10**15))],
    }
    for payloads in bad.values():
        for payload in payloads:
            sender.put(KEY, payload)
    near = msgspec.structs.replace(pose, t_ns=now + MAX_AHEAD_NS // 2)  # within the margin
    sender.put(KEY, encode(near))
    wait_for(lambda: received, 5, "the good sample")
    assert received == [near]
    assert {k: bus.counters[f"{k}:{KEY}"] for k in bad} == {k: len(v) for k, v in bad.items()}
