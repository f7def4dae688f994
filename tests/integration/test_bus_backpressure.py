"""A starved receiver slows its publisher down and loses nothing: not yet (a known limit).

On a loaded machine a role can get no CPU for seconds. zenoh closes a link on which a BLOCK
publication has waited ``wait_before_close`` (5 s by default), and every sample queued on it is
lost: one trial under double load recorded 23,709 sequence gaps and placed nothing. Raising the
limit (60 s) made this test pass, but a clock-sync query in flight on the congested path then froze
the flow until the limit (1 run in 3), and a frozen role is judged hung after 10 s silent and
idle; so the default stays until clock sync no longer uses queries (docs/supervision.md). This
test is the measure of that fix: it fails today, strictly.
"""

from __future__ import annotations

import threading
import time

import msgspec
import pytest
import zenoh

from runtime.bus import Bus, BusSettings, zenoh_config
from runtime.clock import SessionClock
from runtime.keys import OPTITRACK_POSE
from runtime.messages import RigidBodyPose
from tests.support.roles import free_port, wait_for
from tests.support.samples import sample_message

pytestmark = pytest.mark.slow

STALL_S = 7.0  # longer than zenoh's default 5 s
SAMPLES = 50_000


@pytest.mark.xfail(strict=True, reason="zenoh closes a link blocked 5 s; see the module docstring")
def test_a_receiver_starved_past_zenohs_default_loses_nothing() -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    clock = SessionClock(time.time_ns() - 10**9)
    settings = BusSettings("bp", (endpoint,))
    pose = sample_message(RigidBodyPose)
    assert isinstance(pose, RigidBodyPose)
    got: list[int] = []
    stalled = threading.Event()

    def on_pose(msg: RigidBodyPose) -> None:
        got.append(msg.seq)
        if msg.seq == 100 and not stalled.is_set():
            stalled.set()
            time.sleep(STALL_S)  # the receiving role gets no CPU for a while

    launcher = Bus(settings, "launcher", clock, serve_clock=True)  # serves the clock, as in a session
    receiver, sender = Bus(settings, "fusion", clock), Bus(settings, "optitrack", clock)
    with zenoh.open(zenoh_config("router", [endpoint], [])), launcher, receiver, sender:
        receiver.subscribe(OPTITRACK_POSE, on_pose)
        pub = sender.publisher(OPTITRACK_POSE)
        wait_for(lambda: pub.matching, 10, "the subscription to reach the publisher")
        t0 = time.monotonic()
        for _ in range(SAMPLES):
            pub.publish(msgspec.structs.replace(pose, t_ns=clock.now_ns()))
        blocked_s = time.monotonic() - t0
        wait_for(lambda: len(got) >= SAMPLES, 15, f"{SAMPLES} samples (got {len(got)})")
        time.sleep(0.2)
    assert stalled.is_set() and blocked_s > STALL_S - 1, "the publisher never waited: the test says nothing"
    assert got == list(range(SAMPLES))
