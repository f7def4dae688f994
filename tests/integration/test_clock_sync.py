"""Clock offsets across hosts: a role whose host clock runs 250 ms ahead of the launcher's.

The role is the real optitrack role (simulated backend) in its own process, started the way the
launcher starts roles, except that its session clock's source is shifted by +250 ms: the clock is
injected (``SessionClock.source_ns``), so no config key or environment variable is involved. The
test plays the launcher: it serves the clock only after the role has published for a while, so the
recording holds samples from before the role's first measurement too, and records what arrives.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from runtime import keys
from runtime.bus import Bus, BusSettings
from runtime.clock import SessionClock
from runtime.clockcorrect import BOUNDARY_NS, read_corrected
from runtime.clocksync import serve_clock
from runtime.config import load_config_text
from runtime.launcher import free_port
from runtime.messages import MESSAGE_TYPES, ClockOffset, RigidBodyPose, decode
from runtime.recording import RecordingWriter
from runtime.role import SessionInfo

SKEW_NS = 250_000_000
QUICKEST_NS = 40_000_000  # the quickest of a second's frames reaches the observer within this
SKEWED_ROLE = """
import importlib, sys, time
from pathlib import Path
from runtime.role import run

def main(ctx):
    ctx.clock.source_ns = lambda: time.time_ns() + {skew}  # this host's clock runs ahead
    return importlib.import_module("devices.optitrack").main(ctx)

sys.exit(run("optitrack", Path(sys.argv[1]), main))
"""


def spawn(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    with log.open("wb") as out:
        return subprocess.Popen([sys.executable, *args], stdout=out, stderr=subprocess.STDOUT)


def test_skewed_role_is_measured_and_its_samples_corrected(tmp_path: Path) -> None:
    config = load_config_text("roles:\n  optitrack: {}\n", "test")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    info = SessionInfo("clk", time.time_ns(), 1.0, (endpoint,), str(tmp_path), config.to_json())
    session_json = tmp_path / "session.json"
    session_json.write_text(info.to_json())
    # every process starts before this one opens a zenoh session (never fork after opening one)
    router = spawn(["-m", "runtime.role", "router", str(session_json)], tmp_path / "router.log")
    role = spawn(["-c", SKEWED_ROLE.format(skew=SKEW_NS), str(session_json)], tmp_path / "optitrack.log")
    clock = SessionClock(info.epoch_ns, info.time_scale)
    pose_key = keys.SessionKeys("clk").data(*keys.OPTITRACK_POSE)
    clock_key = keys.SessionKeys("clk").data("optitrack", keys.CLOCK_STREAM)
    received: list[tuple[str, bytes, int]] = []
    try:
        with Bus(BusSettings("clk", info.connect), "observer", clock) as bus:
            bus.subscribe_raw(bus.keys.all_data, lambda k, p: received.append((k, p, clock.now_ns())))
            deadline = time.monotonic() + 15
            while sum(k == pose_key for k, _, _ in received) < 60:  # 0.5 s of frames, unsynced
                assert time.monotonic() < deadline and role.poll() is None, (
                    tmp_path / "optitrack.log"
                ).read_text()
                time.sleep(0.05)
            server = serve_clock(bus.session, bus.keys.clock, clock)
            deadline = time.monotonic() + 5
            while not any(k == clock_key for k, _, _ in received):
                assert time.monotonic() < deadline, "the role never measured its offset"
                time.sleep(0.05)
            time.sleep(0.6)  # frames after the measurement
            server.undeclare()
    finally:
        for p in (role, router):
            p.terminate()
            p.wait(timeout=10)

    recording = tmp_path / "rec.mcap"
    with RecordingWriter(recording, {"session": "clk", "time_scale": "1.0"}) as writer:
        for key, payload, recv_ns in received:
            stream = tuple(key.split("/")[2:])
            type_name = keys.STREAM_TYPES.get((stream[0], stream[1]))
            if type_name is not None:
                writer.write_raw(key, type_name, payload, recv_ns, decode(payload, MESSAGE_TYPES[type_name]))

    (offset,) = [decode(p, ClockOffset) for k, p, _ in received if k == clock_key]
    # The NTP bound: an offset measured over a round trip is off by at most half of it (a loaded
    # machine makes the round trip longer), plus a millisecond for the two processes' clock reads.
    err_ns = offset.rtt_ns // 2 + 1_000_000
    assert offset.offset_ns == pytest.approx(-SKEW_NS, abs=err_ns)
    assert offset.previous_offset_ns == 0 and pose_key in offset.keys

    synced_at = next(i for i, (k, _, _) in enumerate(received) if k == clock_key)
    raw = [(i, decode(p, RigidBodyPose).t_ns, r) for i, (k, p, r) in enumerate(received) if k == pose_key]
    # How far a frame is stamped ahead of its arrival: the host's skew minus its time on the way,
    # which a loaded machine makes long (a median 90 ms was seen). The quickest frame is the one
    # that shows the clock: no frame is ever ahead by more than the skew, and the quickest is close.
    before = [t - r for i, t, r in raw if i < synced_at]
    assert SKEW_NS - QUICKEST_NS <= max(before) <= SKEW_NS + 1_000_000
    # After the measurement the role stamps corrected times. A frame stamped with the old clock just
    # before the switch may still arrive after the offset (another key): only next to it, where the
    # reader tells the two apart by the lag.
    after = [(t, r) for i, t, r in raw if i > synced_at]
    stale = [t for t, r in after if t - r > err_ns]
    assert all(abs(t - SKEW_NS - offset.t_ns) <= BOUNDARY_NS for t in stale), (stale, offset.t_ns)
    fresh = [t - r for t, r in after if t - r <= err_ns]
    assert fresh, (len(after), stale[:3], [t - r for t, r in after][:10], offset)
    assert -QUICKEST_NS <= max(fresh) <= err_ns

    fixed = [r for r in read_corrected(recording) if r.key == pose_key]
    assert len(fixed) == len(raw)
    lag_ns = [r.log_time_ns - r.message.t_ns for r in fixed]
    ahead = [x for x in lag_ns if x < -err_ns]  # an uncorrected sample would be 250 ms ahead
    assert not ahead, f"{len(ahead)} of {len(lag_ns)} samples still ahead after the correction: {ahead[:5]}"
    assert min(lag_ns) <= QUICKEST_NS
