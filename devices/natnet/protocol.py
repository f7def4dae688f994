"""NatNet packets: ``uint16 message_id, uint16 payload_bytes``, then the payload.

:func:`decode_packet` turns one UDP payload into a typed, frozen record and :func:`encode_packet`
does the reverse. Frames and model definitions depend on the stream's NatNet version (the
server's, from NAT_SERVERINFO); the other messages do not. On any bytes at all, decoding either
returns a record or raises a :class:`~devices.natnet.errors.NatNetError` subclass.
"""

from __future__ import annotations

import struct
from typing import TypeAlias

from devices.natnet.errors import NatNetError, OversizedPacket, TruncatedPacket, UnknownMessage
from devices.natnet.frame import FrameOfData
from devices.natnet.ids import MAX_PACKET_BYTES, MessageId
from devices.natnet.modeldef import ModelDefinitions
from devices.natnet.sender import Connect, Discovery, ServerInfo
from devices.natnet.simple import (
    Disconnect,
    EchoRequest,
    EchoResponse,
    KeepAlive,
    MessageString,
    Request,
    RequestFrameOfData,
    RequestModelDef,
    Response,
    UnrecognizedRequest,
)
from devices.natnet.version import NATNET_3_0, Version, check_supported
from devices.natnet.wire import Reader, Writer

Packet: TypeAlias = (
    Connect
    | Discovery
    | ServerInfo
    | Request
    | Response
    | RequestModelDef
    | ModelDefinitions
    | RequestFrameOfData
    | FrameOfData
    | MessageString
    | Disconnect
    | KeepAlive
    | EchoRequest
    | EchoResponse
    | UnrecognizedRequest
)

_HEADER = struct.Struct("<HH")
HEADER_BYTES = _HEADER.size

PACKET_TYPES: dict[MessageId, type[Packet]] = {
    cls.message_id: cls
    for cls in (
        Connect,
        Discovery,
        ServerInfo,
        Request,
        Response,
        RequestModelDef,
        ModelDefinitions,
        RequestFrameOfData,
        FrameOfData,
        MessageString,
        Disconnect,
        KeepAlive,
        EchoRequest,
        EchoResponse,
        UnrecognizedRequest,
    )
}


def peek_message_id(data: bytes | bytearray | memoryview) -> int:
    """The message id of a packet, without decoding it (raises TruncatedPacket if < 2 bytes)."""
    if len(data) < 2:
        raise TruncatedPacket(f"packet of {len(data)} bytes has no message id")
    return int.from_bytes(bytes(data[:2]), "little")


def decode_packet(data: bytes | bytearray | memoryview, version: Version = NATNET_3_0) -> Packet:
    """Decode one whole UDP payload; every byte the header declares must be consumed."""
    check_supported(version)
    if len(data) > MAX_PACKET_BYTES:
        raise OversizedPacket(f"packet of {len(data)} bytes exceeds the UDP maximum {MAX_PACKET_BYTES}")
    if len(data) < HEADER_BYTES:
        raise TruncatedPacket(f"packet of {len(data)} bytes is shorter than the {HEADER_BYTES}-byte header")
    message_id, payload_bytes = _HEADER.unpack_from(data)
    end = HEADER_BYTES + payload_bytes
    _check_length(len(data), end, data)
    try:
        cls = PACKET_TYPES[MessageId(message_id)]
    except (ValueError, KeyError) as err:
        raise UnknownMessage(f"message id {message_id} at offset 0 is not a NatNet message") from err
    r = Reader(data, HEADER_BYTES, end)
    packet = cls.read(r, version)
    r.expect_end(f"{cls.__name__} (message id {message_id})")
    return packet


def _check_length(actual: int, declared_end: int, data: bytes | bytearray | memoryview) -> None:
    if actual < declared_end:
        raise TruncatedPacket(
            f"header at offset 2 declares {declared_end - HEADER_BYTES} payload bytes, "
            f"datagram holds {actual - HEADER_BYTES}"
        )
    # The official Python sample appends one NUL to every request beyond the declared size.
    extra = actual - declared_end
    if extra and not (extra == 1 and data[declared_end] == 0):
        raise OversizedPacket(
            f"{extra} bytes beyond the {declared_end - HEADER_BYTES} payload bytes the header declares "
            f"(from offset {declared_end})"
        )


def encode_packet(packet: Packet, version: Version = NATNET_3_0) -> bytes:
    """The whole UDP payload for ``packet``, laid out for NatNet ``version``."""
    check_supported(version)
    w = Writer()
    packet.write(w, version)
    if HEADER_BYTES + len(w) > MAX_PACKET_BYTES:
        name = type(packet).__name__
        raise OversizedPacket(f"{name} needs {len(w)} payload bytes, more than one datagram holds")
    return _HEADER.pack(packet.message_id, len(w)) + bytes(w.buffer)


__all__ = [
    "HEADER_BYTES",
    "PACKET_TYPES",
    "NatNetError",
    "Packet",
    "decode_packet",
    "encode_packet",
    "peek_message_id",
]
