"""The file-order reader walks chunk records itself: it must read exactly what the mcap library reads."""

from __future__ import annotations

import struct
from pathlib import Path

import msgspec
import pytest
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from runtime.messages import MESSAGE_TYPES, SCHEMA_PREFIX, decode
from runtime.recording import RecordedMessage, RecordingError, RecordingWriter, read_messages
from tests.support.samples import SAMPLES


def _library(path: Path, keys: set[str] | None) -> list[RecordedMessage]:
    """The mcap library's own file-order iteration, decoded the same way."""
    out = []
    with path.open("rb") as f:
        for schema, channel, m in make_reader(f).iter_messages(topics=keys, log_time_order=False):
            assert schema is not None and schema.name.startswith(SCHEMA_PREFIX)
            msg = decode(m.data, MESSAGE_TYPES[schema.name[len(SCHEMA_PREFIX) :]])
            out.append(RecordedMessage(channel.topic, msg, m.log_time, m.publish_time, m.sequence))
    return out


def _record(path: Path, n: int = 3000) -> list[str]:
    """Every sample type on its own key, interleaved over many small chunks."""
    keys = [f"bc/s/{type(s).__name__.lower()}/{k}" for k, s in enumerate(SAMPLES)]
    with RecordingWriter(path, {"participant": "P01"}, chunk_size=4096) as w:
        for i in range(n):
            k = i % len(SAMPLES)
            msg = msgspec.structs.replace(SAMPLES[k], seq=i // len(SAMPLES), t_ns=1000 + i)
            w.write(keys[k], msg, 2000 + i)
    return keys


def _recompress(src: Path, dst: Path, compression: CompressionType) -> None:
    with src.open("rb") as f, dst.open("wb") as out:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        w = Writer(out, chunk_size=4096, compression=compression)
        w.start()
        schemas = {sid: w.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()}
        ids = {
            cid: w.register_channel(c.topic, c.message_encoding, schemas[c.schema_id])
            for cid, c in summary.channels.items()
        }
        for _, channel, m in reader.iter_messages(log_time_order=False):
            w.add_message(ids[channel.id], m.log_time, m.data, m.publish_time, m.sequence)
        w.finish()


def test_file_order_reader_equals_the_library(tmp_path: Path) -> None:
    path = tmp_path / "r.mcap"
    keys = _record(path)
    everything = list(read_messages(path, log_time_order=False))
    assert len(everything) == 3000
    assert everything == _library(path, None)
    some = {keys[1], keys[4]}
    picked = list(read_messages(path, some, log_time_order=False))
    assert {m.key for m in picked} == some and picked == _library(path, some)
    # log-time order goes through the library and holds the same messages
    assert sorted(read_messages(path), key=lambda m: m.log_time_ns) == sorted(
        everything, key=lambda m: m.log_time_ns
    )


@pytest.mark.parametrize("compression", [CompressionType.NONE, CompressionType.LZ4])
def test_other_chunk_compressions(tmp_path: Path, compression: CompressionType) -> None:
    _record(tmp_path / "zstd.mcap", 500)
    _recompress(tmp_path / "zstd.mcap", tmp_path / "other.mcap", compression)
    expected = list(read_messages(tmp_path / "zstd.mcap", log_time_order=False))
    assert list(read_messages(tmp_path / "other.mcap", log_time_order=False)) == expected


def test_a_damaged_chunk_is_a_recording_error(tmp_path: Path) -> None:
    path = tmp_path / "r.mcap"
    _record(path, 500)
    data = bytearray(path.read_bytes())
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    start = sorted(c.chunk_start_offset for c in summary.chunk_indexes)[1]
    data[start + 60 : start + 400] = bytes(340)  # zeros over the compressed records
    path.write_bytes(bytes(data))
    with pytest.raises(RecordingError, match=r"r\.mcap"):
        list(read_messages(path, log_time_order=False))


def _claim_chunk_size(path: Path, in_header: bool, in_index: bool, size: int) -> None:
    """Make the file's first chunk claim ``size`` bytes uncompressed, in its header and/or its index."""
    data = bytearray(path.read_bytes())
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    first = min(c.chunk_start_offset for c in summary.chunk_indexes)
    if in_header:  # opcode, record length, start time, end time, then the uncompressed size
        data[first + 25 : first + 33] = struct.pack("<Q", size)
    if in_index:  # the summary's chunk index records end with the uncompressed size
        footer = len(data) - 8 - 29  # magic; footer: opcode, length, summary start, offset start, crc
        (summary_start,) = struct.unpack_from("<Q", data, footer + 9)
        data[footer + 25 : footer + 29] = bytes(4)  # no summary crc to check
        pos = summary_start
        while data[pos] != Opcode.FOOTER:
            (length,) = struct.unpack_from("<Q", data, pos + 1)
            if data[pos] == Opcode.CHUNK_INDEX and struct.unpack_from("<Q", data, pos + 25)[0] == first:
                data[pos + 9 + length - 8 : pos + 9 + length] = struct.pack("<Q", size)
            pos += 9 + length
    path.write_bytes(bytes(data))


@pytest.mark.parametrize(
    ("in_header", "in_index", "log_time_order"),
    [(True, False, False), (True, True, False), (True, True, True), (False, True, True)],
)
def test_a_chunk_claiming_a_terabyte_is_refused_not_allocated(
    tmp_path: Path, in_header: bool, in_index: bool, log_time_order: bool
) -> None:
    """(The mcap library, which reads in log-time order, trusts a chunk's header when its index is
    right: only the index is checked there.)"""
    path = tmp_path / "r.mcap"
    _record(path, 500)
    _claim_chunk_size(path, in_header, in_index, 1 << 40)
    with pytest.raises(RecordingError, match=r"r\.mcap: chunk at byte \d+ claims 1099511627776 bytes"):
        list(read_messages(path, log_time_order=log_time_order))
