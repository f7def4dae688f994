"""Every message round-trips through JSON and validates against its own JSON Schema."""

import json

import jsonschema
import pytest

from runtime import messages as m
from runtime.keys import STREAM_TYPES, SessionKeys
from tests.support.samples import SAMPLES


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
