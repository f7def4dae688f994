"""The stream and role tables: everything derived from them agrees with them, and the protocol
document describes every stream with its message type."""

from __future__ import annotations

import re
from pathlib import Path

from blockcopy.simulate.channels import ROLE_STREAMS
from runtime import keys, streams
from runtime.config import ROLE_NAMES
from runtime.messages import MESSAGE_TYPES
from runtime.role import ROLE_MODULES
from runtime.security import PUBLISHERS

REPO = Path(__file__).resolve().parents[3]


def test_every_stream_is_declared_once_with_a_message_type() -> None:
    pairs = [s.pair for s in streams.STREAMS]
    assert len(pairs) == len(set(pairs))
    assert all(MESSAGE_TYPES[s.type_name] is s.type for s in streams.STREAMS)


def test_the_derived_tables_follow_the_declarations() -> None:
    names = tuple(r.name for r in streams.ROLES)
    assert ROLE_NAMES == names == keys.CLOCK_ROLES
    assert set(ROLE_MODULES) == {"router", *names}
    assert {s.pair: s.type_name for s in streams.STREAMS}.items() <= keys.STREAM_TYPES.items()
    assert all(keys.STREAM_TYPES[(r, keys.CLOCK_STREAM)] == "ClockOffset" for r in names)
    for role in (streams.LAUNCHER, *streams.ROLES):  # the router lets each publish its own streams
        assert all(s.role in PUBLISHERS[role.name] for s in role.publishes), role
    assert ROLE_STREAMS["game"] == (keys.GAME_EVENTS, keys.GAME_STATE)  # no manual-play pointer


def test_a_stream_gives_its_key_and_its_topic_suffix() -> None:
    session = keys.SessionKeys("S1")
    assert session.data(*keys.FUSION_GAZE) == "bc/S1/fusion/gaze"
    assert keys.FUSION_GAZE.suffix == "/fusion/gaze"
    assert streams.clock_stream("game").pair == ("game", "clock")


def test_the_protocol_document_lists_every_stream_with_its_type() -> None:
    text = (REPO / "docs" / "protocol.md").read_text()
    rows = dict(re.findall(r"^\| `bc/<s>/([a-z]+/[a-z]+)` \| `(\w+)` \|", text, flags=re.MULTILINE))
    assert rows == {str(s): s.type_name for s in streams.STREAMS}
