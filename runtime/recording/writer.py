"""Writing a recording: :class:`RecordingWriter` (a channel and schema per key, the session and
summary metadata, a flush at least every :data:`FLUSH_INTERVAL_NS` so a crash loses little), its
per-channel counters (:class:`ChannelStats`) and the faster chunk builder it swaps into the mcap
library's writer."""

from __future__ import annotations

import json
import struct
import time
from collections.abc import Callable
from dataclasses import InitVar, dataclass, field
from pathlib import Path
from typing import IO, Any

from mcap._chunk_builder import ChunkBuilder
from mcap.opcode import Opcode
from mcap.records import Message as McapMessage
from mcap.records import MessageIndex
from mcap.writer import CompressionType, Writer

from runtime import __version__
from runtime.messages import MESSAGE_TYPES, SEQ_MAX, Message, encode, json_schema_bytes, schema_name
from runtime.recording.errors import RecordingError
from runtime.recording.metadata import CONFIG_ATTACHMENT, SESSION_METADATA, SUMMARY_METADATA, SessionMetadata
from runtime.scene import SCENE_SCHEMAS, SceneBuilder, encode_scene, schema_bytes

FLUSH_INTERVAL_NS = 200_000_000  # < 250 ms: what a crash may lose at most
U64_MAX = 2**64 - 1  # MCAP's times


_MESSAGE_HEADER = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log, publish


class _FastChunkBuilder(ChunkBuilder):
    """The mcap library's chunk builder, with a message written in one ``struct`` call instead of
    seven: the same bytes, a third of the time (a batch simulation writes millions of messages)."""

    def add_message(self, message: McapMessage) -> None:
        log_time, data = message.log_time, message.data
        # packed first: a value the header cannot hold raises before anything is changed
        header = _MESSAGE_HEADER.pack(
            Opcode.MESSAGE,
            22 + len(data),
            message.channel_id,
            message.sequence,
            log_time,
            message.publish_time,
        )
        if self.num_messages == 0 or log_time < self.message_start_time:
            self.message_start_time = log_time
        self.message_end_time = max(self.message_end_time, log_time)
        index = self.message_indices.get(message.channel_id)
        if index is None:
            index = self.message_indices[message.channel_id] = MessageIndex(message.channel_id, [])
        buffer = self.record_writer._buffer
        index.records.append((log_time, buffer.tell()))
        self.num_messages += 1
        buffer.write(header)
        buffer.write(data)


def _use_fast_chunks(writer: Writer) -> None:
    """Swap in :class:`_FastChunkBuilder` where this mcap version has the builder we expect."""
    attribute = "_Writer__chunk_builder"
    current = getattr(writer, attribute, None)
    if type(current) is ChunkBuilder and hasattr(current.record_writer, "_buffer"):
        setattr(writer, attribute, _FastChunkBuilder())


@dataclass
class ChannelStats:
    """Per-channel counters: messages written, sequence gaps (missing seqs), reorders."""

    messages: int = 0
    gaps: int = 0
    out_of_order: int = 0
    next_seq: int | None = None

    def see(self, seq: int) -> None:
        self.messages += 1
        if self.next_seq is not None:
            if seq > self.next_seq:
                self.gaps += seq - self.next_seq
            elif seq < self.next_seq:
                self.out_of_order += 1
                return
        self.next_seq = seq + 1


@dataclass
class RecordingWriter:
    """Writes one MCAP recording; a context manager. ``close`` twice is harmless.

    ``monotonic_ns`` times the periodic flush (at least every 200 ms of real time, so a crash
    loses less than 250 ms of data). With ``scene``, the Foxglove scene channels it makes from the
    messages written (:mod:`runtime.scene`) are written alongside them, and each is handed to
    ``on_scene(topic, payload, log_time_ns)`` once written (the recorder's live copy).
    """

    path: Path
    session_metadata: SessionMetadata | dict[str, str]
    config_yaml: str | None = None
    chunk_size: int = 256 * 1024
    monotonic_ns: Callable[[], int] = time.monotonic_ns
    stats: dict[str, ChannelStats] = field(default_factory=dict)
    scene: SceneBuilder | None = None
    on_scene: Callable[[str, bytes, int], None] | None = None
    fast_chunks: InitVar[bool] = True

    def __post_init__(self, fast_chunks: bool) -> None:
        self.path = Path(self.path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: IO[bytes] | None = self.path.open("wb")
        self._writer = Writer(self._file, chunk_size=self.chunk_size, compression=CompressionType.ZSTD)
        if fast_chunks:
            _use_fast_chunks(self._writer)
        self._writer.start(profile="", library=f"blockcopy/{__version__}")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._last_flush_ns = self.monotonic_ns()
        given = self.session_metadata
        meta = {
            "software_version": __version__,
            **(given.to_mcap() if isinstance(given, SessionMetadata) else given),
        }
        self._writer.add_metadata(SESSION_METADATA, meta)
        if self.config_yaml is not None:
            self._writer.add_attachment(
                0, 0, CONFIG_ATTACHMENT, "application/yaml", self.config_yaml.encode()
            )
        self.flush()

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _channel(self, key: str, type_name: str) -> int:
        channel = self._channels.get(key)
        if channel is None:
            schema = self._schemas.get(type_name)
            if schema is None:
                cls = MESSAGE_TYPES[type_name]
                schema = self._writer.register_schema(schema_name(cls), "jsonschema", json_schema_bytes(cls))
                self._schemas[type_name] = schema
            channel = self._writer.register_channel(key, "json", schema)
            self._channels[key] = channel
            self.stats[key] = ChannelStats()
        return channel

    def write_raw(self, key: str, type_name: str, payload: bytes, log_time_ns: int, msg: Message) -> None:
        """Write an already-encoded, already-validated payload of ``msg``. A message MCAP cannot
        hold (``seq`` beyond a uint32, a time beyond a uint64) raises :class:`RecordingError`
        before anything is written: the file stays valid."""
        if self._file is None:
            raise RecordingError(f"{self.path}: write after close")
        log_ns, publish_ns = max(0, log_time_ns), max(0, msg.t_ns)
        if not (0 <= msg.seq <= SEQ_MAX and log_ns <= U64_MAX and publish_ns <= U64_MAX):
            raise RecordingError(
                f"{self.path}: {key} message seq {msg.seq}, t_ns {msg.t_ns}, log time {log_time_ns}: "
                f"MCAP holds a seq of 0..{SEQ_MAX} and times of 0..{U64_MAX}"
            )
        channel = self._channel(key, type_name)
        self.stats[key].see(msg.seq)
        self._writer.add_message(channel, log_ns, payload, publish_time=publish_ns, sequence=msg.seq)
        if self.scene is not None:
            for topic, scene_msg in self.scene.observe(msg):
                self._write_scene(topic, scene_msg, log_ns, publish_ns)
        self.maybe_flush()

    def _write_scene(self, topic: str, message: dict[str, Any], log_ns: int, publish_ns: int) -> None:
        """One scene message, on its channel in Foxglove's well-known schema."""
        channel = self._channels.get(topic)
        if channel is None:
            name = SCENE_SCHEMAS[topic]
            schema = self._writer.register_schema(name, "jsonschema", schema_bytes(name))
            channel = self._channels[topic] = self._writer.register_channel(topic, "json", schema)
            self.stats[topic] = ChannelStats()
        stats = self.stats[topic]
        seq = stats.messages
        stats.see(seq)
        payload = encode_scene(message)
        self._writer.add_message(channel, log_ns, payload, publish_time=publish_ns, sequence=seq)
        if self.on_scene is not None:
            self.on_scene(topic, payload, log_ns)

    def write(self, key: str, msg: Message, log_time_ns: int) -> None:
        self.write_raw(key, type(msg).__name__, encode(msg), log_time_ns, msg)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        if self._file is not None:
            self._writer.add_metadata(name, data)

    def maybe_flush(self) -> None:
        if self.monotonic_ns() - self._last_flush_ns >= FLUSH_INTERVAL_NS:
            self.flush()

    def flush(self) -> None:
        if self._file is not None:
            self._writer.flush()
            self._last_flush_ns = self.monotonic_ns()

    def summary(self) -> dict[str, Any]:
        return {
            key: {"messages": s.messages, "gaps": s.gaps, "out_of_order": s.out_of_order}
            for key, s in self.stats.items()
        }

    def close(self) -> None:
        if self._file is None:
            return
        summary = self.summary()
        self._writer.add_metadata(
            SUMMARY_METADATA,
            {
                "channels": json.dumps(summary, sort_keys=True),
                "total_gaps": str(sum(s["gaps"] for s in summary.values())),
                "total_messages": str(sum(s["messages"] for s in summary.values())),
            },
        )
        self._writer.finish()
        self._file.close()
        self._file = None
