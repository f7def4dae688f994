"""Recover an MCAP recording whose writer died: keep every complete record, write a valid file.

The recorder flushes a finished chunk at least every 200 ms, so a crash loses at most the chunk in
progress. Recovery reads the damaged file record by record (``mcap.stream_reader``, which does not
need the footer or summary that a crash leaves out), stops at the first truncated or corrupt record,
keeps the whole records at the start of a chunk that the end of the file cuts
(:mod:`recorder.partial_chunk`), and writes all of it into a new, indexed file with the same
schemas, channels, messages, metadata and attachments, plus a ``blockcopy.recovery`` metadata
record saying what happened. It never writes over the recording it reads, nor over an existing
file unless told to, and leaves no temporary file behind, whatever the input holds.
"""

from __future__ import annotations

import logging
import os
import secrets
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from mcap.records import Attachment, Channel, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from recorder.partial_chunk import cut_chunk_records
from runtime import __version__

log = logging.getLogger(__name__)

RECOVERY_METADATA = "blockcopy.recovery"
MAGIC = b"\x89MCAP0\r\n"


class RecoveryError(Exception):
    """A file that holds nothing recoverable (not MCAP at all)."""


@dataclass(frozen=True)
class Recovered:
    source: Path
    output: Path
    messages: int
    last_log_time_ns: int | None
    complete: bool  # the source already had its footer (nothing was lost)


def is_finished(path: Path) -> bool:
    """Whether ``path`` ends with the MCAP footer magic, as a finished file does."""
    try:
        with path.open("rb") as f:
            f.seek(0, os.SEEK_END)
            if f.tell() < 2 * len(MAGIC):
                return False
            f.seek(-len(MAGIC), os.SEEK_END)
            return f.read() == MAGIC
    except OSError:
        return False


def check_output(source: Path, output: Path, force: bool = False) -> None:
    """Raise :class:`RecoveryError` unless ``output`` may be written: never the source itself,
    and not an existing file unless ``force``."""
    if output.resolve() == source.resolve() or (output.exists() and output.samefile(source)):
        raise RecoveryError(f"{output}: is the recording being recovered; choose another --out")
    if output.exists() and not force:
        raise RecoveryError(f"{output}: exists; remove it or pass --force to replace it")


@dataclass
class _Reading:
    """Why reading a source stopped ("" at its end) and how many records a cut chunk gave."""

    stopped: str = ""
    salvaged: int = 0


def _records(f: BinaryIO, reading: _Reading) -> Iterator[object]:
    """The records of ``f`` up to the first one that cannot be read, then the whole records at the
    start of that one if it is a chunk the end of the file cut (:mod:`recorder.partial_chunk`)."""
    records = StreamReader(f, validate_crcs=True).records
    end = 0  # where the record being read starts: the end of the last one read
    while True:
        try:
            record = next(records)
        except StopIteration:
            return
        except Exception as err:  # a cut or corrupt file ends in many types, struct.error among them
            reading.stopped = f"{type(err).__name__}: {err}"
            salvaged = cut_chunk_records(f, end)
            reading.salvaged = len(salvaged)
            yield from salvaged
            return
        end = f.tell()
        yield record


def recover(source: Path, output: Path, force: bool = False) -> Recovered:
    """Write every complete record of ``source`` into a valid, indexed ``output``.

    ``output`` is written through a temporary file beside it, which is removed on any failure; an
    existing ``output`` is replaced only with ``force``, and the source never.
    """
    source, output = Path(source), Path(output)
    check_output(source, output, force)
    with source.open("rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise RecoveryError(f"{source}: not an MCAP file (no magic)")
    # a new name of our own ("x": never an existing file), with the permissions a recording gets
    tmp = output.with_name(f".{output.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp")
    out = tmp.open("xb")
    try:
        with source.open("rb") as f, out:
            count, last_time, complete, stop = _copy(f, out, source)
        _publish(tmp, output, force)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    log.info("recovered %s → %s: %d messages (%s)", source, output, count, stop or "complete")
    return Recovered(source, output, count, last_time, complete)


def _copy(f: BinaryIO, out: BinaryIO, source: Path) -> tuple[int, int | None, bool, str]:
    """Copy the readable records of ``f`` into a new MCAP file ``out``: (messages, last log time,
    whether the end of the data was reached, why reading stopped or "")."""
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    count, last_time, complete = 0, None, False
    reading = _Reading()
    writer = Writer(out, compression=CompressionType.ZSTD)
    writer.start(profile="", library=f"blockcopy/{__version__} recover")
    for record in _records(f, reading):
        if isinstance(record, Schema):
            schemas[record.id] = writer.register_schema(record.name, record.encoding, record.data)
        elif isinstance(record, Channel):
            channels[record.id] = writer.register_channel(
                record.topic, record.message_encoding, schemas.get(record.schema_id, 0), record.metadata
            )
        elif isinstance(record, Message) and record.channel_id in channels:
            writer.add_message(
                channels[record.channel_id],
                record.log_time,
                record.data,
                record.publish_time,
                record.sequence,
            )
            count += 1
            last_time = record.log_time if last_time is None else max(last_time, record.log_time)
        elif isinstance(record, Metadata):
            writer.add_metadata(record.name, dict(record.metadata))
        elif isinstance(record, Attachment):
            writer.add_attachment(
                record.create_time, record.log_time, record.name, record.media_type, record.data
            )
        elif isinstance(record, DataEnd | Footer):
            complete = True  # what follows is the summary, which the writer makes anew
            break
    writer.add_metadata(
        RECOVERY_METADATA,
        {
            "source": source.name,
            "messages": str(count),
            "last_log_time_ns": str(last_time) if last_time is not None else "",
            "stopped_at": reading.stopped or "end of data",
            "records_from_a_cut_chunk": str(reading.salvaged),
        },
    )
    writer.finish()
    return count, last_time, complete, reading.stopped


def _publish(tmp: Path, output: Path, force: bool) -> None:
    """Give the finished ``tmp`` its name: atomically, and without replacing a file that appeared
    meanwhile unless ``force`` (a hard link fails if the name exists)."""
    if force:
        tmp.replace(output)
        return
    try:
        os.link(tmp, output)
    except FileExistsError as err:
        raise RecoveryError(f"{output}: exists; remove it or pass --force to replace it") from err
    except OSError:  # a file system without hard links (FAT on a USB stick)
        if output.exists():
            raise RecoveryError(f"{output}: exists; remove it or pass --force to replace it") from None
        tmp.replace(output)
        return
    tmp.unlink()


def recover_in_place(path: Path) -> Recovered:
    """Recover an unfinished ``path``: the original is kept as ``<name>.partial``, the recovered
    file takes its name."""
    path = Path(path)
    partial = path.with_name(path.name + ".partial")
    path.replace(partial)
    return recover(partial, path)
