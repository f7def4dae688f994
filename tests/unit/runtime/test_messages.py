"""Every message round-trips through JSON and validates against its own JSON Schema."""

import json

import jsonschema
import pytest

from runtime import messages as m
from runtime.keys import STREAM_TYPES, SessionKeys

SAMPLES: list[m.Message] = [
    m.RigidBodyPose(
        t_ns=5,
        device_t_ns=7,
        frame_number=1,
        body_id=2,
        body_name="robot",
        position_m=(0.1, 0.2, 0.3),
        orientation_xyzw=(0.0, 0.0, 0.0, 1.0),
        mean_error_m=0.001,
        valid=True,
        latency_ns=5_500_000,
    ),
    m.GazeRay(t_ns=1, device_t_ns=2, origin_mm=None, direction=None, valid=False),
    m.GazeRay(
        t_ns=1,
        device_t_ns=2,
        origin_mm=(1.0, 2.0, 600.0),
        direction=(0.0, 0.0, -1.0),
        valid=True,
        pupil_mm=3.2,
    ),
    m.HandleEvent(t_ns=1, device_t_ns=1, kind="rotate"),
    m.ScreenGaze(t_ns=3, x_mm=10.0, y_mm=20.0, valid=True, on_screen=True, eye_distance_mm=640.0),
    m.TipPosition(t_ns=3, x_mm=1.0, y_mm=2.0, z_mm=3.0, valid=True),
    m.GameState(
        t_ns=9,
        trial=1,
        running=True,
        objects=[
            m.GameObject(
                id="cell/0", kind="cell", block_type=1, orientation=3, x_mm=1.0, y_mm=2.0, size_mm=65.0
            )
        ],
        held=m.HeldPiece(block_type=1, orientation=2, from_id="stock/1"),
        gripper="closed",
        gripper_progress=1.0,
        tip_x_mm=None,
        tip_y_mm=None,
        placed=3,
        to_place=19,
    ),
    m.GameEvent(t_ns=4, trial=0, kind="pick", object_id="stock/2", handle_seq=9),
    m.GazeSegment(t_ns=1, start_ns=2, end_ns=3, from_mm=(0.0, 0.0), to_mm=(1.0, 1.0)),
    m.TipSegment(t_ns=1, start_ns=2, end_ns=3, from_mm=(0.0, 0.0, 1.0), to_mm=(1.0, 1.0, 1.0)),
    m.HandleCommand(t_ns=1, at_ns=5, kind="trigger_down"),
    m.IntentPrediction(
        t_ns=1,
        action="pick",
        candidates=[m.Candidate(id="stock/0", probability=0.7)],
        predicted_id="stock/0",
        compute_ns=1000,
    ),
    m.SessionEvent(t_ns=1, kind="role_restarted", role="game", exit_code=-9, restarts=1),
    m.RoleStatus(t_ns=1, role="game", pid=3, state="ready", counters={"a": 1}),
    m.SessionControl(t_ns=1, command="start_trial", trial=2, trial_name="t", seed=4),
]


@pytest.mark.parametrize("msg", SAMPLES, ids=lambda x: type(x).__name__)
def test_round_trip_and_schema(msg: m.Message) -> None:
    payload = m.encode(msg)
    assert m.decode(payload, type(msg)) == msg
    schema = m.json_schema(type(msg))
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(json.loads(payload), schema)


def test_every_type_has_a_sample() -> None:
    assert {type(s).__name__ for s in SAMPLES} == set(m.MESSAGE_TYPES)


@pytest.mark.parametrize(
    "payload",
    [
        b"",
        b"not json",
        b"[]",
        b'{"t_ns": "x"}',
        b'{"t_ns": 1, "kind": "explode", "device_t_ns": 1}',
        b'{"t_ns": 1, "kind": "rotate", "device_t_ns": 1, "extra": 2}',
        b"{" + b" " * (m.MAX_PAYLOAD_BYTES + 1),
    ],
)
def test_malformed_payloads_raise_message_error(payload: bytes) -> None:
    with pytest.raises(m.MessageError):
        m.decode(payload, m.HandleEvent)


def test_keys_separate_data_and_control() -> None:
    k = SessionKeys("s1")
    assert k.data("optitrack", "pose") == "bc/s1/optitrack/pose"
    assert k.status("game") == "bc/s1/@status/game"
    assert k.control == "bc/s1/@control"
    assert k.all_data == "bc/s1/**"
    with pytest.raises(ValueError):
        k.data("@status", "x")
    with pytest.raises(ValueError):
        SessionKeys("a/b")
    assert all(name in m.MESSAGE_TYPES for name in STREAM_TYPES.values())
