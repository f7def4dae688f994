"""Recover an MCAP recording whose writer died: keep every complete record, write a valid file.

The recorder flushes a finished chunk at least every 200 ms, so a crash loses at most the chunk in
progress. Recovery reads the damaged file record by record (``mcap.stream_reader``, which does not
need the footer or summary that a crash leaves out), stops at the first truncated or corrupt record,
and writes everything before it into a new, indexed file with the same schemas, channels, messages,
metadata and attachments, plus a ``blockcopy.recovery`` metadata record saying what happened.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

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


def recover(source: Path, output: Path) -> Recovered:
    """Write every complete record of ``source`` into a valid, indexed ``output``."""
    source, output = Path(source), Path(output)
    with source.open("rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise RecoveryError(f"{source}: not an MCAP file (no magic)")
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    count, last_time, complete, error = 0, None, False, ""
    tmp = output.with_suffix(output.suffix + ".tmp")
    with source.open("rb") as f, tmp.open("wb") as out:
        writer = Writer(out, compression=CompressionType.ZSTD)
        writer.start(profile="", library=f"blockcopy/{__version__} recover")
        try:
            for record in StreamReader(f, validate_crcs=True).records:
                if isinstance(record, Schema):
                    schemas[record.id] = writer.register_schema(record.name, record.encoding, record.data)
                elif isinstance(record, Channel):
                    channels[record.id] = writer.register_channel(
                        record.topic,
                        record.message_encoding,
                        schemas.get(record.schema_id, 0),
                        record.metadata,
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
                    complete = True
        except (McapError, EOFError, ValueError, OSError) as err:
            error = f"{type(err).__name__}: {err}"
        writer.add_metadata(
            RECOVERY_METADATA,
            {
                "source": source.name,
                "messages": str(count),
                "last_log_time_ns": str(last_time) if last_time is not None else "",
                "stopped_at": error or "end of data",
            },
        )
        writer.finish()
    tmp.replace(output)
    log.info("recovered %s → %s: %d messages (%s)", source, output, count, error or "complete")
    return Recovered(source, output, count, last_time, complete)


def recover_in_place(path: Path) -> Recovered:
    """Recover an unfinished ``path``: the original is kept as ``<name>.partial``, the recovered
    file takes its name."""
    path = Path(path)
    partial = path.with_name(path.name + ".partial")
    path.replace(partial)
    return recover(partial, path)
