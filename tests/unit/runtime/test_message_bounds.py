"""Well-typed but absurd values: whatever a message type accepts, MCAP holds, the code can compute
with, and is physically possible; everything else is a :class:`MessageError`."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any

import msgspec
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from runtime import messages as m
from runtime.recording import RecordingWriter, read_messages
from tests.support.samples import SAMPLES, sample_message

SEQ_MAX = 2**32 - 1  # MCAP's sequence is a uint32
INT64 = (-(2**63), 2**63 - 1)
MAX_ABS_MM, MAX_ABS_M = 1e6, 1e3

ints = st.integers(-(2**70), 2**70) | st.sampled_from([-1, 2**32, 2**63, 2**64, -(2**63) - 1])
floats = st.floats(allow_nan=False, allow_infinity=False) | st.sampled_from([1e308, -1e308, 1e7, 2e3])


def scalar_fields(msg: m.Message) -> list[str]:
    """Fields holding an int, a float or a tuple of floats (what a mutation below replaces)."""
    raw = msgspec.to_builtins(msg)
    return sorted(k for k, v in raw.items() if _number(v) or (isinstance(v, list) and v and _number(v[0])))


def _number(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


@st.composite
def mutated(draw: st.DrawFn) -> tuple[type[m.Message], str, dict[str, Any]]:
    """A sample message as JSON-ready builtins with one number (or one vector component) replaced."""
    msg = draw(st.sampled_from(SAMPLES))
    raw = msgspec.to_builtins(msg)
    name = draw(st.sampled_from(scalar_fields(msg)))
    value = raw[name]
    if isinstance(value, list):
        i = draw(st.integers(0, len(value) - 1))
        value[i] = draw(floats)
    elif isinstance(value, int):
        raw[name] = draw(ints)
    else:
        raw[name] = draw(floats)
    return type(msg), name, raw


def check_bounds(name: str, value: object) -> None:
    values = value if isinstance(value, tuple) else (value,)
    for v in values:
        if isinstance(v, bool) or v is None:
            continue
        if isinstance(v, int):
            assert INT64[0] <= v <= INT64[1], (name, v)
            if name in ("seq", "source_seq", "handle_seq"):
                assert 0 <= v <= SEQ_MAX, (name, v)
            if name == "t_ns":
                assert v >= 0, (name, v)
        elif isinstance(v, float):
            assert math.isfinite(v), (name, v)
            limit = MAX_ABS_M if name.endswith("_m") else MAX_ABS_MM
            assert abs(v) <= limit, (name, v)


@settings(max_examples=400, deadline=None)
@given(case=mutated())
def test_an_accepted_message_holds_only_bounded_numbers(
    case: tuple[type[m.Message], str, dict[str, Any]],
) -> None:
    cls, name, raw = case
    try:
        msg = m.decode(msgspec.json.encode(raw), cls)
    except m.MessageError:
        return
    check_bounds(name, getattr(msg, name))


@settings(max_examples=60, deadline=None)
@given(case=mutated())
def test_an_accepted_message_is_written_and_read_back(
    case: tuple[type[m.Message], str, dict[str, Any]],
) -> None:
    cls, _, raw = case
    payload = msgspec.json.encode(raw)
    try:
        msg = m.decode(payload, cls)
    except m.MessageError:
        return
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "one.mcap"
        with RecordingWriter(path, {"participant": "P01"}) as writer:
            writer.write_raw("bc/s/x/y", cls.__name__, payload, 10, msg)
        (back,) = list(read_messages(path))
    assert (back.message, back.sequence, back.publish_time_ns) == (msg, msg.seq, msg.t_ns)


tiny = st.floats(-1e-7, 1e-7)


@settings(max_examples=100, deadline=None)
@given(q=st.tuples(tiny, tiny, tiny, tiny))
def test_a_valid_pose_needs_an_orientation(q: tuple[float, float, float, float]) -> None:
    pose = msgspec.structs.replace(sample_message(m.RigidBodyPose), orientation_xyzw=q)
    with pytest.raises(m.MessageError, match="orientation"):
        m.decode(m.encode(pose), m.RigidBodyPose)
    untracked = msgspec.structs.replace(pose, valid=False)  # what Motive sends for a lost body
    assert m.decode(m.encode(untracked), m.RigidBodyPose) == untracked


@settings(max_examples=100, deadline=None)
@given(d=st.tuples(tiny, tiny, tiny))
def test_a_valid_gaze_ray_needs_a_direction(d: tuple[float, float, float]) -> None:
    ray = next(s for s in SAMPLES if isinstance(s, m.GazeRay) and s.valid)
    with pytest.raises(m.MessageError, match="direction"):
        m.decode(m.encode(msgspec.structs.replace(ray, direction=d)), m.GazeRay)


def test_valid_screen_gaze_needs_its_point() -> None:
    gaze = msgspec.structs.replace(sample_message(m.ScreenGaze), x_mm=None)  # NaN is null in JSON
    with pytest.raises(m.MessageError, match="x_mm"):
        m.decode(m.encode(gaze), m.ScreenGaze)


def test_json_schema_shows_the_bounds() -> None:
    pose = m.json_schema(m.RigidBodyPose)["properties"]
    assert pose["seq"]["maximum"] == SEQ_MAX and pose["seq"]["minimum"] == 0
    assert pose["t_ns"]["minimum"] == 0 and pose["t_ns"]["maximum"] == INT64[1]
    assert [c["maximum"] for c in pose["position_m"]["prefixItems"]] == [MAX_ABS_M] * 3
    gaze = m.json_schema(m.ScreenGaze)["properties"]
    (number,) = [s for s in gaze["x_mm"]["anyOf"] if s.get("type") == "number"]
    assert (number["minimum"], number["maximum"]) == (-MAX_ABS_MM, MAX_ABS_MM)


@pytest.mark.parametrize(
    ("cls", "changes"),
    [
        (m.ScreenGaze, {"seq": 2**32}),
        (m.ScreenGaze, {"t_ns": -1}),
        (m.ScreenGaze, {"t_ns": 2**64}),
        (m.ScreenGaze, {"x_mm": 1e308}),
        (m.RigidBodyPose, {"position_m": (0.0, 2e3, 0.0)}),
        (m.RigidBodyPose, {"orientation_xyzw": (0.0, 0.0, 0.0, 0.0)}),
    ],
)
def test_out_of_range_is_told_apart_from_malformed(cls: type[m.Message], changes: dict[str, Any]) -> None:
    raw = msgspec.to_builtins(msgspec.structs.replace(sample_message(cls), **changes))
    with pytest.raises(m.OutOfRange):
        m.decode(msgspec.json.encode(raw), cls)
    raw["t_ns"] = "soon"
    with pytest.raises(m.MessageError) as info:
        m.decode(msgspec.json.encode(raw), cls)
    assert not isinstance(info.value, m.OutOfRange)


def test_how_far_ahead_a_sample_may_be_scales_with_the_session() -> None:
    gaze = sample_message(m.ScreenGaze)
    at = [msgspec.structs.replace(gaze, t_ns=10**9 + ahead) for ahead in (4 * 10**9, 6 * 10**9, 10**15)]
    assert [m.ahead_of_clock(g, 10**9) is None for g in at] == [True, False, False]
    # at 10x, clocks 0.6 s apart (real time) put a sample 6 s of session time ahead
    assert [m.ahead_of_clock(g, 10**9, time_scale=10) is None for g in at] == [True, True, False]
