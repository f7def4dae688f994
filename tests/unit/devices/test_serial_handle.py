"""The serial handle's line protocol: the pure parser, the line splitter, and the reader on a real
pyserial ``loop://`` port (bytes written into the loop come back as events)."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from itertools import count

import pytest
import serial

from devices.serial_handle import (
    MAX_LINE_BYTES,
    DeviceEvent,
    HandleLineReader,
    LineSplitter,
    UnknownLine,
    parse_line,
)
from runtime.messages import HandleEvent


@pytest.mark.parametrize(
    ("line", "expected"),
    [
        (b"T1", DeviceEvent("trigger_down")),
        (b"T0", DeviceEvent("trigger_up")),
        (b"R", DeviceEvent("rotate")),
        (b"T1\r", DeviceEvent("trigger_down")),
        (b"  R  ", DeviceEvent("rotate")),
        (b"T1@1234", DeviceEvent("trigger_down", 1_234_000_000)),
        (b"T0@0", DeviceEvent("trigger_up", 0)),
        (b"R@12.5", DeviceEvent("rotate", 12_500_000)),
        (b"R@12.000001", DeviceEvent("rotate", 12_000_001)),
        (b"T1@4294967295", DeviceEvent("trigger_down", 4_294_967_295_000_000)),
        (b"", None),
        (b"\r", None),
        (b"# handle firmware 1.2", None),
    ],
)
def test_parse_line(line: bytes, expected: DeviceEvent | None) -> None:
    assert parse_line(line) == expected


@pytest.mark.parametrize(
    "line",
    [b"T2", b"t1", b"X", b"T1@", b"T1@-5", b"T1@1.2345678", b"T1 @5", b"R@1e3", b"T1T0", b"\xff\xfe", b"RR"],
)
def test_parse_line_rejects_what_is_not_in_the_protocol(line: bytes) -> None:
    with pytest.raises(UnknownLine, match="not one of T1, T0, R"):
        parse_line(line)


def test_splitter_joins_partial_lines_and_drops_overlong_ones() -> None:
    splitter = LineSplitter()
    assert splitter.feed(b"T") == []
    assert splitter.feed(b"1\nT0\nR") == [b"T1", b"T0"]
    assert splitter.feed(b"\n") == [b"R"]
    assert splitter.feed(b"x" * (MAX_LINE_BYTES + 1)) == []  # no newline yet, already too long
    assert splitter.feed(b"yyy\nT1\n") == [b"T1"]
    assert splitter.feed(b"z" * (MAX_LINE_BYTES + 5) + b"\nR\n") == [b"R"]
    assert splitter.overlong == 2


@pytest.fixture
def loop() -> Iterator[serial.SerialBase]:
    port = serial.serial_for_url("loop://", timeout=0.05)
    yield port
    port.close()


def read_events(reader: HandleLineReader, n: int) -> list[HandleEvent]:
    events: list[HandleEvent] = []
    for _ in range(50):
        events += reader.poll()
        if len(events) >= n:
            break
    return events


def test_reader_turns_loop_bytes_into_events(
    loop: serial.SerialBase, caplog: pytest.LogCaptureFixture
) -> None:
    clock = count(1_000, 1_000)
    reader = HandleLineReader(loop, lambda: next(clock))
    caplog.set_level(logging.WARNING, logger="devices.serial_handle")
    loop.write(b"# hello\r\nT1@1500\r\nbogus\nT0\nnope\nR@2000.25\n")
    events = read_events(reader, 3)
    assert [(e.kind, e.device_t_ns) for e in events] == [
        ("trigger_down", 1_500_000_000),
        ("trigger_up", events[1].t_ns),  # no device timestamp: the receive time
        ("rotate", 2_000_250_000),
    ]
    assert all(e.t_ns >= 1_000 for e in events)
    assert reader.counters() == {"unknown_lines": 2, "overlong_lines": 0}
    assert len([r for r in caplog.records if r.name == "devices.serial_handle"]) == 1  # logged once

    loop.write(b"T")
    assert reader.poll() == []  # half a line: nothing yet
    loop.write(b"1\n" + b"#" * 200 + b"\nR\n")
    later = read_events(reader, 2)
    assert [e.kind for e in later] == ["trigger_down", "rotate"]
    assert later[0].t_ns > events[-1].t_ns
    assert reader.counters() == {"unknown_lines": 2, "overlong_lines": 1}
    assert reader.events == 5


def test_reader_returns_nothing_on_a_quiet_port(loop: serial.SerialBase) -> None:
    reader = HandleLineReader(loop, lambda: 0)
    assert reader.poll() == []
