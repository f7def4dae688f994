"""A NatNet client over UDP, unicast or multicast, without threads.

The client talks to the server's command port from one socket (connect, model definitions,
keep-alives) and receives frames on a data socket: in unicast on a local port the server sends
to (by default the port the server announces in NAT_SERVERINFO), in multicast on the group's
port. Frames that arrive on the command socket are accepted too. Keep-alives go out while the
caller waits in :meth:`NatNetClient.receive_frame`. Bytes that do not decode are counted by kind,
logged once per kind, and dropped: nothing a peer sends can make the client raise.
"""

from __future__ import annotations

import contextlib
import logging
import selectors
import socket
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType
from typing import TypeVar

from devices.natnet.errors import MissingRigidBody, NatNetError, NatNetTimeout
from devices.natnet.frame import FrameOfData
from devices.natnet.frame_parts import RigidBody
from devices.natnet.ids import DEFAULT_COMMAND_PORT, MAX_PACKET_BYTES
from devices.natnet.modeldef import ModelDefinitions
from devices.natnet.protocol import Packet, decode_packet, encode_packet
from devices.natnet.sender import Connect, Sender, ServerInfo
from devices.natnet.simple import Disconnect, KeepAlive, MessageString, RequestModelDef
from devices.natnet.udp import open_multicast_receiver, open_udp
from devices.natnet.version import NATNET_3_0, Version, check_supported

log = logging.getLogger(__name__)

W = TypeVar("W", ServerInfo, ModelDefinitions)

COUNTER_KINDS = ("truncated", "oversized", "unknown", "malformed", "unsupported")


@dataclass(frozen=True)
class ClientConfig:
    """Where the server is and how frames reach us. Ports 0..65535; ``None`` means "as announced"."""

    server_address: str = "127.0.0.1"
    command_port: int = DEFAULT_COMMAND_PORT
    local_address: str = "0.0.0.0"
    data_port: int | None = None
    multicast: bool = False
    multicast_group: str | None = None
    multicast_interface: str = "0.0.0.0"
    keepalive_interval_s: float = 1.0
    client_name: str = "blockcopy"
    client_natnet_version: Version = NATNET_3_0

    def __post_init__(self) -> None:
        for name in ("command_port", "data_port"):
            port = getattr(self, name)
            if port is not None and not 0 <= port <= 65535:
                raise ValueError(f"ClientConfig.{name} = {port}: expected 0..65535")
        if not self.keepalive_interval_s > 0:
            raise ValueError(f"ClientConfig.keepalive_interval_s = {self.keepalive_interval_s}: expected > 0")


@dataclass(frozen=True)
class ReceivedFrame:
    """A decoded frame, the client clock's time when its datagram was read, and its sender."""

    frame: FrameOfData
    receive_t_ns: int
    source: tuple[str, int]


class NatNetClient:
    """A NatNet client. Use as a context manager; call :meth:`connect`, then :meth:`receive_frame`.

    ``clock`` stamps received frames (nanoseconds, the caller's clock, e.g. the session clock);
    waiting and keep-alive timing use the host's monotonic clock.
    """

    def __init__(self, config: ClientConfig, clock: Callable[[], int] = time.monotonic_ns):
        self.config = config
        self._clock = clock
        self._command: socket.socket | None = None
        self._data: socket.socket | None = None
        self._selector: selectors.DefaultSelector | None = None
        self._pending: deque[ReceivedFrame] = deque()
        self._last_keepalive_s = 0.0
        self._logged: set[str] = set()
        self._counters: dict[str, int] = dict.fromkeys(
            ("frames", "model_definitions", "ignored", "keepalives_sent", *COUNTER_KINDS), 0
        )
        self.server_info: ServerInfo | None = None
        self.model_definitions: ModelDefinitions | None = None

    # --- lifecycle ---------------------------------------------------------------------------

    def open(self) -> NatNetClient:
        """Open the command socket (idempotent)."""
        if self._command is None:
            self._command = open_udp(self.config.local_address, 0)
            self._selector = selectors.DefaultSelector()
            self._selector.register(self._command, selectors.EVENT_READ)
        return self

    def close(self) -> None:
        """Say goodbye to the server and close every socket; harmless to call twice."""
        if self._command is not None and self.server_info is not None:
            with contextlib.suppress(OSError):  # the server may be gone already
                self._send(Disconnect())
        for sock in (self._data, self._command):
            if sock is not None:
                sock.close()
        if self._selector is not None:
            self._selector.close()
        self._command = self._data = self._selector = None
        self.server_info = None

    def __enter__(self) -> NatNetClient:
        return self.open()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    # --- handshake ---------------------------------------------------------------------------

    @property
    def version(self) -> Version:
        """The stream's NatNet version (the server's), once connected."""
        return self.server_info.natnet_version if self.server_info else self.config.client_natnet_version

    @property
    def data_address(self) -> tuple[str, int] | None:
        """Where this client receives frames, once connected."""
        return self._data.getsockname() if self._data is not None else None

    def connect(self, timeout_s: float = 2.0, *, model_definitions: bool = True) -> ServerInfo:
        """Send NAT_CONNECT, wait for NAT_SERVERINFO, open the data socket, fetch the models."""
        self.open()
        sender = Sender(self.config.client_name, Version(0, 1), self.config.client_natnet_version)
        self._send(Connect(sender))
        info = self._wait_for(ServerInfo, timeout_s, "NAT_SERVERINFO")
        check_supported(info.natnet_version)
        self.server_info = info
        self._open_data_socket(info)
        if model_definitions:
            self.request_model_definitions(timeout_s)
        return info

    def request_model_definitions(self, timeout_s: float = 2.0) -> ModelDefinitions:
        """Ask for and wait for NAT_MODELDEF; the answer is kept for name lookups."""
        self._send(RequestModelDef())
        return self._wait_for(ModelDefinitions, timeout_s, "NAT_MODELDEF")

    def _open_data_socket(self, info: ServerInfo) -> None:
        if self._data is not None:
            return
        port = info.data_port if self.config.data_port is None else self.config.data_port
        if self.config.multicast:
            group = self.config.multicast_group or info.multicast_group
            self._data = open_multicast_receiver(group, port, self.config.multicast_interface)
        else:
            self._data = open_udp(self.config.local_address, port)
        assert self._selector is not None
        self._selector.register(self._data, selectors.EVENT_READ)

    # --- receiving ---------------------------------------------------------------------------

    def receive_frame(self, timeout_s: float) -> ReceivedFrame | None:
        """The next frame, or ``None`` if none arrives within ``timeout_s`` (0: just poll)."""
        deadline = time.monotonic() + timeout_s
        while not self._pending:
            self._keepalive_if_due()
            remaining = deadline - time.monotonic()
            self._poll(max(0.0, min(remaining, self.config.keepalive_interval_s)))
            if remaining <= 0:
                break
        return self._pending.popleft() if self._pending else None

    def _wait_for(self, cls: type[W], timeout_s: float, what: str) -> W:
        deadline = time.monotonic() + timeout_s
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise NatNetTimeout(
                    f"no {what} from {self.config.server_address}:{self.config.command_port} in {timeout_s} s"
                )
            for packet in self._poll(remaining):
                if isinstance(packet, cls):
                    return packet

    def _poll(self, timeout_s: float) -> list[Packet]:
        """Read every socket that is ready within ``timeout_s``; return what decoded."""
        if self._selector is None:
            raise NatNetError("client is closed: use it as a context manager or call open()")
        packets = []
        for key, _ in self._selector.select(timeout_s):
            sock: socket.socket = key.fileobj  # type: ignore[assignment]
            try:
                data, source = sock.recvfrom(MAX_PACKET_BYTES + 1)
            except (BlockingIOError, InterruptedError):
                continue
            except ConnectionError as err:  # an ICMP "port unreachable" echoed back on some systems
                log.debug("NatNet socket error ignored: %s", err)
                continue
            packet = self._handle(data, source, self._clock())
            if packet is not None:
                packets.append(packet)
        return packets

    def _handle(self, data: bytes, source: tuple[str, int], t_ns: int) -> Packet | None:
        try:
            packet = decode_packet(data, self.version)
        except NatNetError as err:
            self._count_fault(err, source)
            return None
        if isinstance(packet, FrameOfData):
            self._counters["frames"] += 1
            self._pending.append(ReceivedFrame(packet, t_ns, source))
        elif isinstance(packet, ModelDefinitions):
            self._counters["model_definitions"] += 1
            self.model_definitions = packet
        elif isinstance(packet, MessageString):
            log.info("NatNet server says: %s", packet.text)
        elif not isinstance(packet, ServerInfo):
            self._counters["ignored"] += 1
        return packet

    def _count_fault(self, err: NatNetError, source: tuple[str, int]) -> None:
        kind = err.counter if err.counter in self._counters else "malformed"
        self._counters[kind] += 1
        if kind not in self._logged:
            self._logged.add(kind)
            log.warning(
                "dropped a %s NatNet packet from %s:%d: %s (further ones only counted)",
                kind,
                source[0],
                source[1],
                err,
            )

    # --- sending -----------------------------------------------------------------------------

    def _send(self, packet: Packet) -> None:
        if self._command is None:
            raise NatNetError("client is closed: use it as a context manager or call open()")
        server = (self.config.server_address, self.config.command_port)
        self._command.sendto(encode_packet(packet, self.version), server)

    def _keepalive_if_due(self) -> None:
        # Unicast only: Motive drops unicast clients it has not heard from for a while.
        now = time.monotonic()
        if self.config.multicast or self.server_info is None:
            return
        if now - self._last_keepalive_s >= self.config.keepalive_interval_s:
            self._last_keepalive_s = now
            self._send(KeepAlive())
            self._counters["keepalives_sent"] += 1

    # --- lookups -----------------------------------------------------------------------------

    @property
    def counters(self) -> dict[str, int]:
        """Frames received and packets dropped, by kind (a copy)."""
        return dict(self._counters)

    def body_names(self) -> dict[int, str]:
        """Rigid-body id → name, from the model definitions (empty before they arrive)."""
        return self.model_definitions.body_names() if self.model_definitions else {}

    def body_id(self, name: str) -> int:
        """The streaming id of the rigid body called ``name``."""
        names = self.body_names()
        for body_id, body_name in names.items():
            if body_name == name:
                return body_id
        known = sorted(names.values())
        raise MissingRigidBody(f"no rigid body named {name!r} in the model definitions (have {known})")

    def rigid_body(self, frame: FrameOfData, key: int | str) -> RigidBody | None:
        """The body in ``frame`` by streaming id or by name; ``None`` if the frame lacks it."""
        return frame.rigid_body(self.body_id(key) if isinstance(key, str) else key)


__all__ = ["ClientConfig", "NatNetClient", "ReceivedFrame"]
