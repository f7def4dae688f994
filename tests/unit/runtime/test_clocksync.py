"""Clock offsets: the NTP estimate, and their correction when a recording is read."""

from __future__ import annotations

import threading
import time
from itertools import pairwise

import msgspec
import pytest

from runtime import keys
from runtime.clock import MAX_HOLD_NS, SessionClock
from runtime.clockcorrect import ClockCorrection
from runtime.clocksync import ClockSample, best_sample
from runtime.config import ROLE_NAMES
from runtime.messages import ClockOffset, RigidBodyPose
from runtime.recording import RecordedMessage

POSE = "bc/s/optitrack/pose"
CLOCK = "bc/s/optitrack/clock"


def test_offset_is_server_time_minus_the_midpoint() -> None:
    s = ClockSample.from_times(t0_ns=1_000, server_ns=10_600, t1_ns=2_000)
    assert (s.offset_ns, s.rtt_ns) == (9_100, 1_000)
    assert best_sample([s, ClockSample(5, 300), ClockSample(7, 900)]) == ClockSample(5, 300)
    assert best_sample([]) is None


def test_clock_offset_moves_session_time_and_host_time() -> None:
    c = SessionClock(epoch_ns=1_000, time_scale=2.0, source_ns=lambda: 5_000, offset_ns=-500)
    assert c.now_ns() == (5_000 - 500 - 1_000) * 2
    assert c.to_host_ns(c.now_ns()) == 5_000


def test_every_role_has_a_clock_stream() -> None:
    assert keys.CLOCK_ROLES == ROLE_NAMES
    assert all(keys.STREAM_TYPES[(r, keys.CLOCK_STREAM)] == "ClockOffset" for r in ROLE_NAMES)


def pose(t_ns: int, log_ns: int) -> RecordedMessage:
    msg = RigidBodyPose(
        t_ns=t_ns, device_t_ns=0, frame_number=0, body_id=1, body_name="r",
        position_m=(0.0, 0.0, 0.0), orientation_xyzw=(0.0, 0.0, 0.0, 1.0), mean_error_m=0.0, valid=True,
    )  # fmt: skip
    return RecordedMessage(POSE, msg, log_ns, t_ns, 0)


def offset(t_ns: int, log_ns: int, offset_ns: int, previous_ns: int) -> RecordedMessage:
    msg = ClockOffset(
        t_ns=t_ns, role="optitrack", host="h", offset_ns=offset_ns, previous_offset_ns=previous_ns,
        rtt_ns=100, keys=[POSE],
    )  # fmt: skip
    return RecordedMessage(CLOCK, msg, log_ns, t_ns, 0)


@pytest.mark.parametrize("scale", [1.0, 4.0])
def test_samples_before_the_first_measurement_are_corrected(scale: float) -> None:
    skew = 250_000_000 * scale  # the role's clock runs 250 ms ahead until it measures
    records = [
        pose(int(1e9 + skew), int(1e9)),
        pose(int(2e9 + skew), int(2e9)),
        offset(int(3e9), int(3e9), -250_000_000, 0),
        pose(int(3e9 + skew) - 1000, int(3e9) + 10),  # stamped before the step, published after it
        pose(int(4e9), int(4e9)),
    ]
    fixed = ClockCorrection.from_records(records, scale).apply(records)
    assert [r.message.t_ns for r in fixed] == [int(1e9), int(2e9), int(3e9), int(3e9) - 1000, int(4e9)]
    assert [r.publish_time_ns for r in fixed] == [r.message.t_ns for r in fixed]


def test_offsets_are_interpolated_between_measurements() -> None:
    records = [
        offset(0, 0, 1_000, 1_000),
        pose(500, 500),
        offset(1_000, 1_000, 3_000, 1_000),
    ]
    fixed = ClockCorrection.from_records(records, 1.0).apply(records)
    assert fixed[1].message.t_ns == 500 + 1_000  # the drift halfway: 2000 instead of the 1000 used


def test_a_recording_without_measurements_is_unchanged() -> None:
    records = [pose(10, 20), pose(30, 40)]
    assert ClockCorrection.from_records(records, 1.0).apply(records) == records


@pytest.mark.parametrize("scale", [1.0, 4.0])
def test_a_regular_stream_is_split_at_its_step_however_late_its_samples_arrive(scale: float) -> None:
    """A role 250 ms ahead measures its offset while its frames take 150 ms to arrive (a loaded
    machine): more than half the step, so the lag beside the measurement's own cannot tell which
    clock stamped a frame; the stream's steady period, stepping by 250 ms at the switch, can."""
    period, skew = 8_333_333, round(250_000_000 * scale)
    switch = 60  # frames 0..59 stamped ahead, 60.. on the launcher's clock
    records, true_t = [], []
    for n in range(120):
        true_ns = round(1e9 * scale) + n * period
        stamped = true_ns + (skew if n < switch else 0)
        true_t.append(true_ns)
        late = 150_000_000 if switch - 10 <= n < switch + 10 else 1_000_000
        msg = pose(stamped, true_ns + late).message
        records.append(RecordedMessage(POSE, msgspec.structs.replace(msg, seq=n), true_ns + late, stamped, 0))
    mark_ns = true_t[switch] - period // 2
    records.append(offset(mark_ns, mark_ns + 1_000_000, -250_000_000, 0))
    records.sort(key=lambda r: r.log_time_ns)  # the recorder's write order
    fixed = ClockCorrection.from_records(records, scale).apply(records)
    got = sorted(r.message.t_ns for r in fixed if r.key == POSE)
    assert got == true_t


def test_the_clock_never_goes_back_after_a_small_correction() -> None:
    host = [10_000_000_000]
    c = SessionClock(epoch_ns=0, time_scale=10.0, source_ns=lambda: host[0])
    before = c.now_ns()
    c.set_offset(-2_000_000)  # a re-sync 2 ms back (its jitter on a loaded machine)
    assert c.now_ns() == before  # held ...
    host[0] += 1_000_000
    assert c.now_ns() == before
    host[0] += 2_000_000
    assert c.now_ns() == before + 10 * 1_000_000  # ... until the corrected clock has caught up
    c.set_offset(-2_000_000 - MAX_HOLD_NS - 1)  # far off (a first sync): a step back
    assert c.now_ns() < before


def test_the_clock_never_goes_back_across_threads() -> None:
    c = SessionClock(epoch_ns=time.time_ns())
    seen: list[list[int]] = [[] for _ in range(4)]

    def read(out: list[int]) -> None:
        for i in range(20_000):
            out.append(c.now_ns())
            if i % 5_000 == 0:
                c.set_offset(c.offset_ns - 1_000_000)  # small corrections back, as re-syncs make

    threads = [threading.Thread(target=read, args=(out,)) for out in seen]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(all(a <= b for a, b in pairwise(out)) for out in seen)
