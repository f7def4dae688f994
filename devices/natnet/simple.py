"""The small NatNet messages: empty requests, text messages, command responses, echo."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Self

from devices.natnet.ids import MessageId
from devices.natnet.version import Version
from devices.natnet.wire import Reader, Writer


@dataclass(frozen=True)
class _Empty:
    """A message with no payload."""

    message_id: ClassVar[MessageId]

    @classmethod
    def read(cls, r: Reader, version: Version) -> Self:
        return cls()

    def write(self, w: Writer, version: Version) -> None:
        return None


@dataclass(frozen=True)
class RequestModelDef(_Empty):
    """NAT_REQUEST_MODELDEF: ask the server for its data descriptions."""

    message_id: ClassVar[MessageId] = MessageId.REQUEST_MODELDEF


@dataclass(frozen=True)
class RequestFrameOfData(_Empty):
    """NAT_REQUEST_FRAMEOFDATA: ask for the current frame."""

    message_id: ClassVar[MessageId] = MessageId.REQUEST_FRAMEOFDATA


@dataclass(frozen=True)
class Disconnect(_Empty):
    """NAT_DISCONNECT: a client leaves."""

    message_id: ClassVar[MessageId] = MessageId.DISCONNECT


@dataclass(frozen=True)
class KeepAlive(_Empty):
    """NAT_KEEPALIVE: a unicast client is still there."""

    message_id: ClassVar[MessageId] = MessageId.KEEPALIVE


@dataclass(frozen=True)
class UnrecognizedRequest(_Empty):
    """NAT_UNRECOGNIZED_REQUEST: the server's answer to a request it does not know."""

    message_id: ClassVar[MessageId] = MessageId.UNRECOGNIZED_REQUEST


@dataclass(frozen=True)
class Request:
    """NAT_REQUEST: a text command such as ``"Bitstream,4.1"`` or ``"TimelinePlay"``."""

    message_id: ClassVar[MessageId] = MessageId.REQUEST
    command: str

    @classmethod
    def read(cls, r: Reader, version: Version) -> Request:
        return cls(r.cstring("request command"))

    def write(self, w: Writer, version: Version) -> None:
        w.cstring(self.command)


@dataclass(frozen=True)
class MessageString:
    """NAT_MESSAGESTRING: free text from the server."""

    message_id: ClassVar[MessageId] = MessageId.MESSAGESTRING
    text: str

    @classmethod
    def read(cls, r: Reader, version: Version) -> MessageString:
        return cls(r.cstring("message string"))

    def write(self, w: Writer, version: Version) -> None:
        w.cstring(self.text)


@dataclass(frozen=True)
class Response:
    """NAT_RESPONSE: an ``int32`` result code (4-byte payload) or a NUL-terminated text."""

    message_id: ClassVar[MessageId] = MessageId.RESPONSE
    value: int | str

    @classmethod
    def read(cls, r: Reader, version: Version) -> Response:
        if r.remaining == 4:
            return cls(r.i32("response code"))
        return cls(r.cstring("response text"))

    def write(self, w: Writer, version: Version) -> None:
        if isinstance(self.value, int):
            w.i32(self.value)
        else:
            w.cstring(self.value)


@dataclass(frozen=True)
class EchoRequest:
    """Clock-sync ping: the client's own timestamp."""

    message_id: ClassVar[MessageId] = MessageId.ECHOREQUEST
    client_time: int

    @classmethod
    def read(cls, r: Reader, version: Version) -> EchoRequest:
        return cls(r.u64("echo client time"))

    def write(self, w: Writer, version: Version) -> None:
        w.u64(self.client_time)


@dataclass(frozen=True)
class EchoResponse:
    """Clock-sync pong: the client's timestamp echoed, and the server's high-resolution ticks."""

    message_id: ClassVar[MessageId] = MessageId.ECHORESPONSE
    client_time: int
    server_ticks: int

    @classmethod
    def read(cls, r: Reader, version: Version) -> EchoResponse:
        return cls(r.u64("echo client time"), r.u64("echo server ticks"))

    def write(self, w: Writer, version: Version) -> None:
        w.u64(self.client_time)
        w.u64(self.server_ticks)
