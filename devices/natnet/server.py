"""A small NatNet server: for tests, and for the simulated OptiTrack backend.

It answers on a command port (NAT_CONNECT → NAT_SERVERINFO, NAT_REQUEST_MODELDEF → NAT_MODELDEF,
echo requests; keep-alives are noted) from a background thread, and sends frames when told to:
in unicast to every connected client's address at the announced data port, in multicast to the
group. :meth:`NatNetServer.send_raw` sends arbitrary bytes the same way, to replay recorded
packets or to test a client against garbage.
"""

from __future__ import annotations

import logging
import socket
import threading
import time
from collections.abc import Callable
from types import TracebackType

from devices.natnet.errors import NatNetError
from devices.natnet.frame import FrameOfData
from devices.natnet.ids import MAX_PACKET_BYTES
from devices.natnet.modeldef import ModelDefinitions
from devices.natnet.protocol import Packet, decode_packet, encode_packet
from devices.natnet.sender import Connect, ServerInfo
from devices.natnet.simple import (
    Disconnect,
    EchoRequest,
    EchoResponse,
    KeepAlive,
    Request,
    RequestFrameOfData,
    RequestModelDef,
    UnrecognizedRequest,
)
from devices.natnet.udp import open_multicast_sender, open_udp

log = logging.getLogger(__name__)


class NatNetServer:
    """Serve ``server_info`` and ``model_definitions``; stream frames with :meth:`send_frame`.

    ``command_port`` 0 picks a free port (read it back from :attr:`command_port`). ``ticks``
    gives the high-resolution clock for echo responses (default: monotonic ns scaled to
    ``server_info.high_res_clock_hz``).
    """

    def __init__(
        self,
        server_info: ServerInfo,
        model_definitions: ModelDefinitions,
        *,
        host: str = "127.0.0.1",
        command_port: int = 0,
        multicast_interface: str = "127.0.0.1",
        ticks: Callable[[], int] | None = None,
    ):
        self.server_info = server_info
        self.model_definitions = model_definitions
        self._host = host
        self._port = command_port
        self._interface = multicast_interface
        self._ticks = ticks or self._default_ticks
        self._lock = threading.Lock()
        self._clients: dict[tuple[str, int], float] = {}
        self._client_seen = threading.Condition(self._lock)
        self._last_frame: bytes | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._command: socket.socket | None = None
        self._data: socket.socket | None = None
        self.counters: dict[str, int] = {"requests": 0, "bad_requests": 0, "sent": 0}

    def _default_ticks(self) -> int:
        return time.monotonic_ns() * (self.server_info.high_res_clock_hz or 1_000_000_000) // 1_000_000_000

    # --- lifecycle ---------------------------------------------------------------------------

    def open(self) -> NatNetServer:
        """Bind the command port and start answering (idempotent)."""
        if self._command is not None:
            return self
        self._command = open_udp(self._host, self._port)
        self._command.settimeout(0.05)
        if self.server_info.is_multicast:
            self._data = open_multicast_sender(self._interface)
        else:
            self._data = open_udp(self._host, 0)
        self._stop.clear()
        self._thread = threading.Thread(target=self._serve, name="natnet-server", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        """Stop answering and close the sockets; harmless to call twice."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        for sock in (self._command, self._data):
            if sock is not None:
                sock.close()
        self._thread = self._command = self._data = None

    def __enter__(self) -> NatNetServer:
        return self.open()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    @property
    def command_port(self) -> int:
        if self._command is None:
            raise NatNetError("server is not open")
        return int(self._command.getsockname()[1])

    @property
    def clients(self) -> list[tuple[str, int]]:
        """Command addresses of the clients that connected and have not disconnected."""
        with self._lock:
            return list(self._clients)

    def wait_for_clients(self, count: int = 1, timeout_s: float = 2.0) -> bool:
        """Block until ``count`` clients have connected; False on timeout."""
        with self._client_seen:
            return self._client_seen.wait_for(lambda: len(self._clients) >= count, timeout_s)

    # --- streaming ---------------------------------------------------------------------------

    def send_frame(self, frame: FrameOfData) -> int:
        """Serialize ``frame`` in the server's NatNet version and send it; returns destinations."""
        return self.send_raw(encode_packet(frame, self.server_info.natnet_version))

    def send_raw(self, data: bytes) -> int:
        """Send ``data`` as one datagram to every data destination; returns how many."""
        if self._data is None:
            raise NatNetError("server is not open")
        self._last_frame = data
        destinations = self._destinations()
        for address in destinations:
            self._data.sendto(data, address)
        self.counters["sent"] += len(destinations)
        return len(destinations)

    def _destinations(self) -> list[tuple[str, int]]:
        info = self.server_info
        if info.is_multicast:
            return [(info.multicast_group, info.data_port)]
        with self._lock:
            return [(host, info.data_port) for host, _ in self._clients]

    # --- command channel ---------------------------------------------------------------------

    def _serve(self) -> None:
        assert self._command is not None
        while not self._stop.is_set():
            try:
                data, source = self._command.recvfrom(MAX_PACKET_BYTES + 1)
            except TimeoutError:
                continue
            except OSError:
                return
            try:
                request = decode_packet(data, self.server_info.natnet_version)
            except NatNetError as err:
                self.counters["bad_requests"] += 1
                log.debug("bad request from %s: %s", source, err)
                continue
            self.counters["requests"] += 1
            reply = self._answer(request, source)
            if reply is not None:
                self._command.sendto(reply, source)

    def _answer(self, request: Packet, source: tuple[str, int]) -> bytes | None:
        version = self.server_info.natnet_version
        if isinstance(request, Connect):
            with self._client_seen:
                self._clients[source] = time.monotonic()
                self._client_seen.notify_all()
            return encode_packet(self.server_info, version)
        if isinstance(request, RequestModelDef):
            return encode_packet(self.model_definitions, version)
        if isinstance(request, KeepAlive):
            with self._lock:
                if source in self._clients:
                    self._clients[source] = time.monotonic()
            return None
        if isinstance(request, Disconnect):
            with self._lock:
                self._clients.pop(source, None)
            return None
        if isinstance(request, EchoRequest):
            return encode_packet(EchoResponse(request.client_time, self._ticks()), version)
        if isinstance(request, RequestFrameOfData):
            return self._last_frame
        if isinstance(request, Request):
            return encode_packet(UnrecognizedRequest(), version)
        return None
