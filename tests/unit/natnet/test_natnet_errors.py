"""Bad bytes raise one specific NatNetError whose message says what and where; nothing else."""

from __future__ import annotations

import contextlib
import struct
from collections.abc import Callable

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from devices.natnet.errors import (
    MalformedPacket,
    NatNetError,
    OversizedPacket,
    TruncatedPacket,
    UnknownMessage,
)
from devices.natnet.ids import MessageId
from devices.natnet.protocol import decode_packet, encode_packet
from devices.natnet.simple import KeepAlive, RequestModelDef
from devices.natnet.version import Version

FIXTURE_NAMES = [
    "connect_packet_v3.bin",
    "discovery_packet_v3.bin",
    "echorequest_packet_v3.bin",
    "echoresponse_packet_v3.bin",
    "mocapframe_packet_occluded_v3.bin",
    "mocapframe_packet_v3.bin",
    "modeldef_packet_v3.bin",
    "requestmodeldef_packet_v3.bin",
    "serverinfo_packet_v3.bin",
]
VERSIONS = st.sampled_from(
    [Version(2, 0), Version(2, 9), Version(3, 0), Version(4, 0), Version(4, 1), Version(4, 2)]
)
FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def with_payload(data: bytes, payload_bytes: int) -> bytes:
    """``data`` cut to ``payload_bytes`` of payload, with the header fixed to match."""
    return data[:2] + struct.pack("<H", payload_bytes) + data[4 : 4 + payload_bytes]


def test_short_datagram_is_truncated() -> None:
    with pytest.raises(TruncatedPacket, match="shorter than the 4-byte header"):
        decode_packet(b"\x07\x00")


def test_header_longer_than_datagram_is_truncated(packet: Callable[[str], bytes]) -> None:
    with pytest.raises(TruncatedPacket, match="declares 332 payload bytes, datagram holds 331"):
        decode_packet(packet("mocapframe_packet_v3.bin")[:-1])


def test_frame_cut_inside_a_field_names_field_and_offset(packet: Callable[[str], bytes]) -> None:
    data = with_payload(packet("mocapframe_packet_v3.bin"), 330)
    with pytest.raises(TruncatedPacket, match=r"end-of-data tag: needs 4 bytes at offset 332, only 2 left"):
        decode_packet(data)


@pytest.mark.parametrize("name", FIXTURE_NAMES)
def test_every_cut_of_every_fixture_is_a_natnet_error(name: str, packet: Callable[[str], bytes]) -> None:
    data = packet(name)
    for n in range(len(data) - 4):
        if name == "serverinfo_packet_v3.bin" and n == 264:
            continue  # the sender block alone is a valid NatNet 2 server info (tested elsewhere)
        with pytest.raises(NatNetError, match=r"offset \d+"):
            decode_packet(with_payload(data, n))
        with pytest.raises(TruncatedPacket):
            decode_packet(data[: 4 + n])


def test_bytes_beyond_the_declared_payload_are_oversized() -> None:
    with pytest.raises(OversizedPacket, match="2 bytes beyond the 0 payload bytes"):
        decode_packet(encode_packet(KeepAlive()) + b"\0\0")
    with pytest.raises(OversizedPacket, match="exceeds the UDP maximum"):
        decode_packet(bytes(70_000))


def test_one_trailing_nul_after_a_request_is_accepted() -> None:
    # The official Python sample client appends one NUL to every request it sends.
    assert decode_packet(encode_packet(RequestModelDef()) + b"\0") == RequestModelDef()


def test_unknown_message_id() -> None:
    with pytest.raises(UnknownMessage, match="message id 11 at offset 0"):
        decode_packet(struct.pack("<HH", 11, 0))


def test_payload_bytes_left_over_are_malformed() -> None:
    with pytest.raises(MalformedPacket, match="2 unparsed bytes at offset 4"):
        decode_packet(struct.pack("<HH", MessageId.KEEPALIVE, 2) + b"ab")


def test_negative_count_is_malformed(packet: Callable[[str], bytes]) -> None:
    data = bytearray(packet("mocapframe_packet_v3.bin"))
    struct.pack_into("<i", data, 8, -1)  # marker-set count
    with pytest.raises(MalformedPacket, match="marker sets count: negative count -1 at offset 8"):
        decode_packet(bytes(data))


def test_huge_count_fails_fast_as_truncated(packet: Callable[[str], bytes]) -> None:
    data = bytearray(packet("mocapframe_packet_v3.bin"))
    struct.pack_into("<i", data, 12, 2**31 - 1)  # other-marker count
    with pytest.raises(TruncatedPacket, match="other markers count: count 2147483647 at offset 12"):
        decode_packet(bytes(data))


def test_name_that_is_not_utf8_is_malformed(packet: Callable[[str], bytes]) -> None:
    data = bytearray(packet("modeldef_packet_v3.bin"))
    data[12] = 0xFF  # first byte of "RaceQuad"
    with pytest.raises(MalformedPacket, match="rigid body name: text at offset 12 is not UTF-8"):
        decode_packet(bytes(data))


def test_unterminated_string_is_truncated(packet: Callable[[str], bytes]) -> None:
    data = packet("modeldef_packet_v3.bin")
    with pytest.raises(TruncatedPacket, match="marker name: string at offset 238 has no NUL"):
        decode_packet(with_payload(data, len(data) - 5))


@FUZZ
@given(data=st.binary(max_size=400), version=VERSIONS)
def test_random_bytes_raise_only_natnet_errors(data: bytes, version: Version) -> None:
    with contextlib.suppress(NatNetError):
        decode_packet(data, version)


@FUZZ
@given(
    message_id=st.sampled_from([*MessageId, 11, 99, 65535]), payload=st.binary(max_size=400), version=VERSIONS
)
def test_random_payloads_behind_a_valid_header_raise_only_natnet_errors(
    message_id: int, payload: bytes, version: Version
) -> None:
    with contextlib.suppress(NatNetError):
        decode_packet(struct.pack("<HH", message_id, len(payload)) + payload, version)


@FUZZ
@given(
    name=st.sampled_from(FIXTURE_NAMES),
    cut=st.integers(0, 400),
    flips=st.lists(st.tuples(st.integers(0, 400), st.integers(1, 255)), max_size=4),
    version=VERSIONS,
)
def test_damaged_fixtures_raise_only_natnet_errors(
    name: str, cut: int, flips: list[tuple[int, int]], version: Version, packet: Callable[[str], bytes]
) -> None:
    data = bytearray(packet(name))
    for at, mask in flips:
        data[at % len(data)] ^= mask
    for candidate in (bytes(data[:cut]), with_payload(bytes(data), max(0, min(cut, len(data) - 4)))):
        with contextlib.suppress(NatNetError):
            decode_packet(candidate, version)
