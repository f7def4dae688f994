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
from runtime.messages import MAX_AHEAD_NS, MAX_BATCH, RigidBodyPose, encode, encode_batch, split_batch
from tests.support.roles import free_port, wait_for
from tests.support.samples import sample_message

KEY = "bc/bustest/optitrack/pose"
#: The sender waits for room instead of dropping (zenoh's default for a put): every message counts.
BLOCK = zenoh.CongestionControl.BLOCK


@pytest.fixture
def peers() -> Iterator[tuple[zenoh.Session, Bus, list[RigidBodyPose]]]:
    """A plain zenoh peer (the sender) and a role's bus subscribed to ``KEY``."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    clock = SessionClock(time.time_ns() - 10**9)
    bus = Bus(BusSettings("bustest", (endpoint,)), "fusion", clock, serve_clock=True)
    with zenoh.open(zenoh_config("peer", [endpoint], [])) as sender, bus:
        received: list[RigidBodyPose] = []
        bus.subscribe_key(KEY, RigidBodyPose, received.append)
        probe = sender.declare_publisher(KEY)
        wait_for(lambda: probe.matching_status.matching, 10, "the subscription to reach the sender")
        probe.undeclare()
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
            sender.put(KEY, payload, congestion_control=BLOCK)
    near = msgspec.structs.replace(pose, t_ns=now + MAX_AHEAD_NS // 2)  # within the margin
    sender.put(KEY, encode(near), congestion_control=BLOCK)
    wait_for(lambda: received, 5, "the good sample")
    assert received == [near]
    assert {k: bus.counters[f"{k}:{KEY}"] for k in bad} == {k: len(v) for k, v in bad.items()}


def test_a_batch_reaches_the_subscribers_message_by_message(
    peers: tuple[zenoh.Session, Bus, list[RigidBodyPose]],
) -> None:
    sender, bus, received = peers
    samples: list[bytes] = []
    raw: list[bytes] = []
    probes: list[bytes] = []
    # KEY/** is KEY and below it: probes on KEY/probe until one arrives show the watcher declared
    watcher = sender.declare_subscriber(
        f"{KEY}/**",
        lambda s: (probes if str(s.key_expr) != KEY else samples).append(s.payload.to_bytes()),
    )
    bus.subscribe_raw(KEY, lambda k, p: raw.append(p))
    deadline = time.monotonic() + 10
    while not probes and time.monotonic() < deadline:
        bus.session.put(f"{KEY}/probe", b"probe")
        time.sleep(0.05)
    assert probes, "the sender's subscription never reached the bus"
    pose = sample_message(RigidBodyPose)
    assert isinstance(pose, RigidBodyPose)
    n = MAX_BATCH + 44  # two zenoh samples
    sent = bus.publisher_at(KEY, RigidBodyPose).publish_many(
        [msgspec.structs.replace(pose, t_ns=pose.t_ns + i) for i in range(n)]
    )
    wait_for(lambda: len(received) == n and len(samples) == 2, 5, "every message of the batches")
    watcher.undeclare()
    assert [m.seq for m in sent] == list(range(n))
    assert received == sent  # in order, each one decoded and validated on its own
    assert raw == [encode(m) for m in sent]  # and one raw payload each, for the recorder
    assert [len(split_batch(s)) for s in samples] == [MAX_BATCH, 44]
    assert bus.counters[f"sent:{KEY}"] == n


def test_a_bad_message_in_a_batch_is_rejected_alone_and_a_broken_batch_whole(
    peers: tuple[zenoh.Session, Bus, list[RigidBodyPose]],
) -> None:
    sender, bus, received = peers
    pose = sample_message(RigidBodyPose)
    assert isinstance(pose, RigidBodyPose)
    good = [msgspec.structs.replace(pose, seq=i) for i in range(3)]
    out_of_range = encode(msgspec.structs.replace(pose, seq=2**32))
    not_a_batch = b"[" + encode(pose) + b",{"  # one malformed message
    too_many = b"[" + b",".join([encode(pose)] * (MAX_BATCH + 1)) + b"]"
    for payload in (encode_batch([encode(good[0]), out_of_range, encode(good[1])]), not_a_batch, too_many):
        sender.put(KEY, payload, congestion_control=BLOCK)
    sender.put(KEY, encode(good[2]), congestion_control=BLOCK)
    wait_for(lambda: len(received) == 3, 5, "the good samples")
    assert received == good
    assert bus.counters[f"rejected_out_of_range:{KEY}"] == 1
    assert bus.counters[f"rejected:{KEY}"] == 2
