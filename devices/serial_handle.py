"""The handle's ``serial`` backend: a line protocol over a serial port (or any pyserial URL).

The handle's microcontroller sends one ASCII line per event, ended by ``\\n`` (a ``\\r`` before
it is ignored)::

    T1            trigger pulled        (trigger_down)
    T0            trigger released      (trigger_up)
    R             rotate button pressed (rotate)
    T1@123456     the same, with the device's clock in milliseconds (``@ms`` or ``@ms.fraction``,
                  up to 6 fraction digits, i.e. down to nanoseconds)
    # anything    a comment (firmware banner, diagnostics): logged, not an event
    (empty)       ignored (a keep-alive)

Each event becomes a ``HandleEvent`` on ``handle/events``: ``t_ns`` is the session clock when its
bytes were read, ``device_t_ns`` the device's timestamp, or ``t_ns`` itself when the line has none.
A line that is not in the protocol, or longer than :data:`MAX_LINE_BYTES`, is counted
(``serial_unknown_lines``, ``serial_overlong_lines``), the first unknown one logged, and skipped.
If the port fails (unplugged), the role counts ``serial_errors`` and reopens it every second.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

from runtime import keys
from runtime.bus import Bus
from runtime.messages import HandleEvent, HandleKind
from runtime.role import RoleContext

log = logging.getLogger(__name__)

MAX_LINE_BYTES = 64
#: Real seconds a read waits for bytes before the role looks at the stop signal again.
READ_TIMEOUT_S = 0.05
REOPEN_S = 1.0

COMMANDS: dict[str, HandleKind] = {"T1": "trigger_down", "T0": "trigger_up", "R": "rotate"}
_LINE = re.compile(r"(?P<command>[A-Z][0-9]?)(?:@(?P<ms>[0-9]{1,15})(?:\.(?P<frac>[0-9]{1,6}))?)?")


class SerialHandleError(Exception):
    """Base of the serial handle's faults."""


class UnknownLine(SerialHandleError):
    """A line that is not in the handle's protocol; the message quotes it."""


@dataclass(frozen=True)
class DeviceEvent:
    """One event as the device reported it; ``device_t_ns`` ``None`` when it sent no timestamp."""

    kind: HandleKind
    device_t_ns: int | None = None


def parse_line(line: bytes) -> DeviceEvent | None:
    """One line of the protocol (without its ``\\n``) → an event, or ``None`` for blank and
    comment lines. Raises :class:`UnknownLine` for anything else."""
    text = line.rstrip(b"\r").decode("ascii", errors="replace").strip()
    if not text or text.startswith("#"):
        return None
    match = _LINE.fullmatch(text)
    kind = COMMANDS.get(match["command"]) if match else None
    if match is None or kind is None:
        raise UnknownLine(f"serial handle line {text[:MAX_LINE_BYTES]!r} is not one of T1, T0, R [@ms]")
    if match["ms"] is None:
        return DeviceEvent(kind)
    frac = (match["frac"] or "").ljust(6, "0")
    return DeviceEvent(kind, int(match["ms"]) * 1_000_000 + int(frac))


@dataclass
class LineSplitter:
    """Bytes in, whole lines out; a line longer than ``max_bytes`` is dropped (and counted)."""

    max_bytes: int = MAX_LINE_BYTES
    overlong: int = 0
    _buffer: bytearray = field(default_factory=bytearray)
    _discarding: bool = False

    def feed(self, data: bytes) -> list[bytes]:
        lines: list[bytes] = []
        self._buffer += data
        while True:
            end = self._buffer.find(b"\n")
            if end < 0:
                break
            line = bytes(self._buffer[:end])
            del self._buffer[: end + 1]
            if self._discarding or len(line) > self.max_bytes:
                self._discarding = False
                self.overlong += 1
            else:
                lines.append(line)
        if len(self._buffer) > self.max_bytes:  # no end in sight: drop it up to its newline
            self._buffer.clear()
            self._discarding = True
        return lines


class Port(Protocol):
    """The part of ``serial.Serial`` the reader uses."""

    @property
    def in_waiting(self) -> int: ...

    def read(self, size: int = 1) -> bytes: ...


class HandleLineReader:
    """Reads an open port and turns its lines into ``HandleEvent`` records.

    ``now_ns`` stamps the events (the session clock). Counters: ``unknown_lines``,
    ``overlong_lines``, ``events``.
    """

    def __init__(self, port: Port, now_ns: Callable[[], int]):
        self._port, self._now_ns = port, now_ns
        self._splitter = LineSplitter()
        self._logged_unknown = False
        self.unknown_lines = 0
        self.events = 0

    @property
    def overlong_lines(self) -> int:
        return self._splitter.overlong

    def poll(self) -> list[HandleEvent]:
        """The events in the bytes that arrive within the port's timeout (maybe none)."""
        data = self._port.read(max(1, self._port.in_waiting))
        if not data:
            return []
        t_ns = self._now_ns()
        events = []
        for line in self._splitter.feed(data):
            event = self._event(line, t_ns)
            if event is not None:
                events.append(event)
        self.events += len(events)
        return events

    def _event(self, line: bytes, t_ns: int) -> HandleEvent | None:
        try:
            parsed = parse_line(line)
        except UnknownLine as err:
            self.unknown_lines += 1
            if not self._logged_unknown:
                self._logged_unknown = True
                log.warning("%s (further unknown lines are only counted)", err)
            return None
        if parsed is None:
            if line.strip():
                log.info("serial handle says: %s", line.decode("ascii", errors="replace").strip())
            return None
        device_t_ns = t_ns if parsed.device_t_ns is None else parsed.device_t_ns
        return HandleEvent(t_ns=t_ns, device_t_ns=device_t_ns, kind=parsed.kind)

    def counters(self) -> dict[str, int]:
        return {"unknown_lines": self.unknown_lines, "overlong_lines": self.overlong_lines}


def run_serial(ctx: RoleContext, bus: Bus) -> int:
    """The ``serial`` backend: publish every event the handle sends until the role stops."""
    import serial

    cfg = ctx.config.roles.handle
    assert cfg is not None
    pub = bus.publisher(keys.HANDLE_EVENTS)
    mirrored: dict[str, int] = {}
    while not ctx.stop.is_set():
        try:
            port = serial.serial_for_url(cfg.serial.port, baudrate=cfg.serial.baud, timeout=READ_TIMEOUT_S)
        except (serial.SerialException, ValueError) as err:
            bus.fault("serial_errors", f"handle: cannot open {cfg.serial.port}: {err}; retrying")
            bus.set_state("starting", f"waiting for {cfg.serial.port}")
            ctx.wait_stop(REOPEN_S)
            continue
        with port:
            reader = HandleLineReader(port, ctx.clock.now_ns)
            bus.set_state("ready", f"{cfg.serial.port} at {cfg.serial.baud} baud")
            try:
                while not ctx.stop.is_set():
                    for event in reader.poll():
                        pub.publish(event)
                    _mirror(bus, reader.counters(), mirrored)
            except serial.SerialException as err:
                bus.fault("serial_errors", f"handle: {cfg.serial.port} failed: {err}; reopening")
                ctx.wait_stop(REOPEN_S)
        mirrored.clear()
    return 0


def _mirror(bus: Bus, counters: dict[str, int], mirrored: dict[str, int]) -> None:
    for name, value in counters.items():
        delta = value - mirrored.get(name, 0)
        if delta:
            bus.count(f"serial_{name}", delta)
            mirrored[name] = value
