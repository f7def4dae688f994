"""Property-based tests: no payload or config text makes the decoders raise anything unexpected."""

from __future__ import annotations

import contextlib
import json

import msgspec
from hypothesis import given, settings
from hypothesis import strategies as st

from runtime import messages as m
from runtime.config import load_config_text
from runtime.schema import ConfigError
from tests.support.samples import sample_message

TYPES = sorted(m.MESSAGE_TYPES.values(), key=lambda c: c.__name__)
json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=20),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=10), children, max_size=4)
    ),
    max_leaves=20,
)


@settings(max_examples=300, deadline=None)
@given(payload=st.binary(max_size=512), cls=st.sampled_from(TYPES))
def test_random_bytes_raise_only_message_error(payload: bytes, cls: type[m.Message]) -> None:
    with contextlib.suppress(m.MessageError):
        m.decode(payload, cls)


@settings(max_examples=300, deadline=None)
@given(value=json_values, cls=st.sampled_from(TYPES))
def test_random_json_raise_only_message_error(value: object, cls: type[m.Message]) -> None:
    try:
        decoded = m.decode(json.dumps(value).encode(), cls)
    except m.MessageError:
        return
    # whatever is accepted is a valid message that round-trips
    assert m.decode(m.encode(decoded), cls) == decoded


@settings(max_examples=200, deadline=None)
@given(data=st.data(), cls=st.sampled_from(TYPES))
def test_field_mutations_are_rejected_or_valid(data: st.DataObject, cls: type[m.Message]) -> None:
    msg = sample_message(cls)
    raw = msgspec.to_builtins(msg)
    key = data.draw(st.sampled_from(sorted(raw)))
    raw[key] = data.draw(json_values)
    try:
        decoded = m.decode(json.dumps(raw).encode(), cls)
    except m.MessageError:
        return
    assert type(decoded) is cls


yaml_text = st.text(
    alphabet=st.sampled_from(list("abcdefgimnoprstuxy_:- \n[]{},0123456789.!#&*'\"")), max_size=200
)


@settings(max_examples=300, deadline=None)
@given(text=yaml_text)
def test_random_yaml_gives_a_config_or_a_one_line_config_error(text: str) -> None:
    try:
        load_config_text(text, "fuzz.yaml")
    except ConfigError as err:
        assert "\n" not in str(err).strip()
        assert str(err).startswith("fuzz.yaml")


section_keys = st.sampled_from(["session", "screen", "robot", "game", "roles", "bus"])


@settings(max_examples=200, deadline=None)
@given(section=section_keys, value=json_values)
def test_random_section_values_give_a_config_or_a_config_error(section: str, value: object) -> None:
    try:
        load_config_text(json.dumps({section: value}), "fuzz.yaml")
    except ConfigError as err:
        assert str(err).startswith("fuzz.yaml")
