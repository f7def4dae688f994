"""Reading recordings: finding the files (:func:`find_recordings`), their channel topics
(:func:`channel_topics`) and their messages decoded and validated (:func:`read_messages`), in
log-time order through the mcap library or in file order through our own chunk walker."""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import zstandard
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Schema
from mcap.summary import Summary

from runtime.messages import MESSAGE_TYPES, SCHEMA_PREFIX, Message, MessageError, decode
from runtime.recording.errors import RecordingError

#: The largest chunk a reader decompresses. Ours hold 256 KiB (a batch simulation's 4 MiB) plus at
#: most one message of MAX_PAYLOAD_BYTES; a file claiming more is damaged, and must not make the
#: reader allocate what it claims.
MAX_CHUNK_BYTES = 64 << 20


@dataclass(frozen=True)
class RecordedMessage:
    """One message read back from a recording."""

    key: str
    message: Message
    log_time_ns: int
    publish_time_ns: int
    sequence: int


def read_messages(
    path: Path | str, keys: Iterable[str] | None = None, log_time_order: bool = True
) -> Iterator[RecordedMessage]:
    """Every message of a recording in log-time order (or, with ``log_time_order=False``, in the
    order the recorder wrote them), decoded and validated.

    ``keys``: only these topics. Raises :class:`RecordingError` for a file that is not MCAP or a
    message that does not match its schema. :func:`runtime.clockcorrect.read_corrected` reads a
    recording with every role's times on the launcher's clock.
    """
    wanted = set(keys) if keys is not None else None
    with open(path, "rb") as f:
        try:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is not None:
                _check_chunk_sizes(summary)
            if not log_time_order and summary is not None and summary.chunk_indexes:
                records = _file_order(f, summary, wanted)
            else:
                records = (
                    (schema, channel.topic, m.data, m.log_time, m.publish_time, m.sequence)
                    for schema, channel, m in reader.iter_messages(
                        topics=list(wanted) if wanted is not None else None, log_time_order=log_time_order
                    )
                )
            for schema, topic, data, log_time, publish_time, sequence in records:
                if schema is None or not schema.name.startswith(SCHEMA_PREFIX):
                    continue
                cls = MESSAGE_TYPES.get(schema.name[len(SCHEMA_PREFIX) :])
                if cls is None:
                    continue
                try:
                    msg = decode(data, cls)
                except MessageError as err:
                    raise RecordingError(f"{path}: {topic} message {sequence}: {err}") from err
                yield RecordedMessage(topic, msg, log_time, publish_time, sequence)
        except RecordingError as err:
            if str(err).startswith(f"{path}: "):
                raise
            raise RecordingError(f"{path}: {err}") from err  # the chunk walker's, which has no path
        except Exception as err:  # the mcap reader raises many types on corrupt input
            raise RecordingError(f"{path}: not a readable MCAP file ({type(err).__name__}: {err})") from err


#: opcode, record length, start and end time, uncompressed size, crc, length of the compression name
_CHUNK_HEADER = struct.Struct("<BQQQQII")
_RECORD_HEADER = struct.Struct("<BQ")  # opcode, record length
_MESSAGE_FIELDS = struct.Struct("<HIQQ")  # channel, sequence, log time, publish time
_U64 = struct.Struct("<Q")


def _check_chunk_sizes(summary: Summary) -> None:
    """A :class:`RecordingError` for a chunk the summary says exceeds :data:`MAX_CHUNK_BYTES`."""
    for index in summary.chunk_indexes:
        _check_chunk_size(index.chunk_start_offset, index.uncompressed_size, index.chunk_length)


def _check_chunk_size(offset: int, uncompressed: int, compressed: int) -> None:
    if max(uncompressed, compressed) > MAX_CHUNK_BYTES:
        raise RecordingError(
            f"chunk at byte {offset} claims {uncompressed} bytes ({compressed} compressed): "
            f"a reader takes chunks of at most {MAX_CHUNK_BYTES} bytes"
        )


def _file_order(
    f: IO[bytes], summary: Summary, wanted: set[str] | None
) -> Iterator[tuple[Schema | None, str, bytes, int, int, int]]:
    """(schema, topic, data, log time, publish time, sequence) of the messages on ``wanted`` topics, in
    file order, from the chunks the summary indexes. The mcap library's reader builds an object for
    every record of every chunk it opens; recordings interleave a dozen channels, so that took three
    quarters of the time of reading the three the predictor needs. Here the records are walked with
    ``struct`` and only the wanted messages are kept (``tests/unit/runtime/test_recording_reader.py``
    checks the result equals the library's)."""
    channels = {
        cid: (summary.schemas.get(c.schema_id), c.topic)
        for cid, c in summary.channels.items()
        if wanted is None or c.topic in wanted
    }
    for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        if index.message_index_offsets and not channels.keys() & index.message_index_offsets.keys():
            continue
        f.seek(index.chunk_start_offset)
        raw = f.read(index.chunk_length)
        opcode, _, _, _, size, _, n_name = _CHUNK_HEADER.unpack_from(raw)
        if opcode != Opcode.CHUNK:
            raise RecordingError(f"chunk index points at record opcode {opcode:#x}, not a chunk")
        _check_chunk_size(index.chunk_start_offset, size, index.chunk_length)
        at = _CHUNK_HEADER.size
        compression = raw[at : at + n_name].decode()
        (n_data,) = _U64.unpack_from(raw, at + n_name)
        at += n_name + _U64.size
        records = _decompress(compression, raw[at : at + n_data], size)
        pos, end = 0, len(records)
        while pos < end:
            opcode, length = _RECORD_HEADER.unpack_from(records, pos)
            pos += _RECORD_HEADER.size
            if opcode == Opcode.MESSAGE:
                channel, sequence, log_time, publish_time = _MESSAGE_FIELDS.unpack_from(records, pos)
                found = channels.get(channel)
                if found is not None:
                    data = records[pos + _MESSAGE_FIELDS.size : pos + length]
                    yield found[0], found[1], data, log_time, publish_time, sequence
            pos += length
        if pos != end:
            raise RecordingError(f"chunk at byte {index.chunk_start_offset}: a record runs past its end")


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "zstd":
        return bytes(zstandard.ZstdDecompressor().decompress(data, max_output_size=size))
    if compression == "":
        return data
    if compression == "lz4":
        import lz4.frame  # the mcap library's optional dependency, as there

        return bytes(lz4.frame.decompress(data))
    raise RecordingError(f"chunk compression {compression!r}, expected zstd, lz4 or none")


def channel_topics(path: Path | str) -> list[str] | None:
    """The recording's channel topics from its summary (``None``: it has no summary)."""
    with open(path, "rb") as f:
        try:
            summary = make_reader(f).get_summary()
        except Exception as err:  # the mcap reader raises many types on corrupt input
            raise RecordingError(f"{path}: not a readable MCAP file ({type(err).__name__}: {err})") from err
    return None if summary is None else [c.topic for c in summary.channels.values()]


#: Where the recorder moves a trial's file when the experimenter redoes the trial: the file is
#: kept, and :func:`find_recordings` does not look inside (name such a file directly to read it).
ABANDONED_DIR = "abandoned"


def find_recordings(paths: Iterable[Path | str]) -> list[Path]:
    """MCAP files named directly or found recursively under directories (skipping the trials
    abandoned to be redone, in ``abandoned/`` folders), sorted."""
    found: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found.extend(
                f for f in sorted(p.rglob("*.mcap")) if ABANDONED_DIR not in f.relative_to(p).parts[:-1]
            )
        elif p.exists():
            found.append(p)
        else:
            raise RecordingError(f"{p}: no such file or directory")
    return found
