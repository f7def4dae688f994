"""The sender block and the handshake messages built on it: connect, discovery, server info."""

from __future__ import annotations

import socket
from dataclasses import dataclass
from typing import ClassVar

from devices.natnet.errors import MalformedPacket
from devices.natnet.ids import DEFAULT_DATA_PORT, DEFAULT_MULTICAST_GROUP, NAME_FIELD_BYTES, MessageId
from devices.natnet.version import NATNET_3_0, Version
from devices.natnet.wire import Reader, Writer

SENDER_BYTES = NAME_FIELD_BYTES + 4 + 4
SERVER_DESCRIPTION_BYTES = 8 + 2 + 1 + 4


def read_version(r: Reader, what: str) -> Version:
    return Version(r.u8(what), r.u8(what), r.u8(what), r.u8(what))


def write_version(w: Writer, version: Version) -> None:
    for part in version.parts():
        w.u8(part)


@dataclass(frozen=True)
class Sender:
    """``sSender``: a 256-byte NUL-padded application name, its version and its NatNet version.

    ``name_tail`` keeps any stale bytes Motive leaves after the name's NUL (empty when they are
    all zero), so a received block can be written back byte for byte.
    """

    name: str
    app_version: Version
    natnet_version: Version
    name_tail: bytes = b""

    @classmethod
    def read(cls, r: Reader) -> Sender:
        name, tail = r.fixed_string(NAME_FIELD_BYTES, "sender name")
        return cls(name, read_version(r, "app version"), read_version(r, "NatNet version"), tail)

    def write(self, w: Writer) -> None:
        w.fixed_string(self.name, NAME_FIELD_BYTES, self.name_tail)
        write_version(w, self.app_version)
        write_version(w, self.natnet_version)


@dataclass(frozen=True)
class ConnectionOptions:
    """``sConnectionOptions`` (NatNet 4): sent after the sender block to ask for a bitstream."""

    subscribed_data_only: bool
    bitstream_version: Version

    @classmethod
    def read(cls, r: Reader) -> ConnectionOptions:
        return cls(r.u8("subscribed-data-only flag") != 0, read_version(r, "requested bitstream"))

    def write(self, w: Writer) -> None:
        w.u8(int(self.subscribed_data_only))
        write_version(w, self.bitstream_version)


@dataclass(frozen=True)
class Connect:
    """NAT_CONNECT: a client introduces itself to the server's command port."""

    message_id: ClassVar[MessageId] = MessageId.CONNECT
    sender: Sender
    options: ConnectionOptions | None = None

    @classmethod
    def read(cls, r: Reader, version: Version) -> Connect:
        sender = Sender.read(r)
        options = ConnectionOptions.read(r) if r.remaining >= 5 else None
        # The official Python sample pads its connect request with NULs; tolerate zeros only.
        padding = r.raw(r.remaining, "connect padding")
        if any(padding):
            raise MalformedPacket(f"connect: {len(padding)} unexpected non-zero bytes after the sender block")
        return cls(sender, options)

    def write(self, w: Writer, version: Version) -> None:
        self.sender.write(w)
        if self.options is not None:
            self.options.write(w)


@dataclass(frozen=True)
class Discovery(Connect):
    """NAT_DISCOVERY: the same sender block, broadcast to find servers."""

    message_id: ClassVar[MessageId] = MessageId.DISCOVERY


@dataclass(frozen=True)
class ServerInfo:
    """NAT_SERVERINFO: the server's sender block and, from NatNet 3, its stream description.

    ``high_res_clock_hz`` is ``None`` for a NatNet 2 server, which sends the sender block only.
    """

    message_id: ClassVar[MessageId] = MessageId.SERVERINFO
    sender: Sender
    high_res_clock_hz: int | None
    data_port: int = DEFAULT_DATA_PORT
    is_multicast: bool = False
    multicast_group: str = DEFAULT_MULTICAST_GROUP

    @property
    def app_name(self) -> str:
        return self.sender.name

    @property
    def app_version(self) -> Version:
        return self.sender.app_version

    @property
    def natnet_version(self) -> Version:
        return self.sender.natnet_version

    @classmethod
    def read(cls, r: Reader, version: Version) -> ServerInfo:
        sender = Sender.read(r)
        if r.remaining == 0:
            return cls(sender, None)
        clock_hz = r.u64("high-resolution clock frequency")
        port = r.u16("data port")
        multicast = r.u8("multicast flag") != 0
        group = socket.inet_ntoa(r.raw(4, "multicast group"))
        return cls(sender, clock_hz, port, multicast, group)

    def write(self, w: Writer, version: Version) -> None:
        self.sender.write(w)
        if self.high_res_clock_hz is None:
            return
        w.u64(self.high_res_clock_hz)
        w.u16(self.data_port)
        w.u8(int(self.is_multicast))
        w.raw(socket.inet_aton(self.multicast_group))


def default_server_info(
    data_port: int = DEFAULT_DATA_PORT,
    *,
    natnet_version: Version = NATNET_3_0,
    clock_hz: int = 10_000_000,
    multicast: bool = False,
    group: str = DEFAULT_MULTICAST_GROUP,
    name: str = "blockcopy-sim",
) -> ServerInfo:
    """A server description for our own test and simulation server."""
    sender = Sender(name, Version(0, 1), natnet_version)
    return ServerInfo(sender, clock_hz, data_port, multicast, group)
