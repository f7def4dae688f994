"""MCAP recordings: the one writer and reader that every producer and consumer of files uses.

A recording has a channel per zenoh key (topic = the key), message encoding ``json``, each channel's
schema the message's JSON Schema (encoding ``jsonschema``, name ``blockcopy.<Type>``), zstd chunks,
``log_time`` = receive time and ``publish_time`` = source time (both session-clock ns), ``sequence``
= the message's ``seq``. Metadata records: ``blockcopy.session`` (written at the start) and
``blockcopy.summary`` (at the end: message counts and sequence gaps per channel).
"""

from __future__ import annotations

import json
import struct
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import InitVar, dataclass, field
from pathlib import Path
from typing import IO, Any, Literal, TypeVar

import zstandard
from mcap._chunk_builder import ChunkBuilder
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Message as McapMessage
from mcap.records import MessageIndex, Schema
from mcap.summary import Summary
from mcap.writer import CompressionType, Writer

from runtime import __version__
from runtime.messages import (
    MESSAGE_TYPES,
    SCHEMA_PREFIX,
    SEQ_MAX,
    Message,
    MessageError,
    decode,
    encode,
    json_schema_bytes,
    schema_name,
)
from runtime.streams import GAME_EVENTS, LAUNCHER_EVENTS, Stream

SESSION_METADATA = "blockcopy.session"
SUMMARY_METADATA = "blockcopy.summary"
CONFIG_ATTACHMENT = "config.yaml"
FLUSH_INTERVAL_NS = 200_000_000  # < 250 ms: what a crash may lose at most
U64_MAX = 2**64 - 1  # MCAP's times
#: The largest chunk a reader decompresses. Ours hold 256 KiB (a batch simulation's 4 MiB) plus at
#: most one message of MAX_PAYLOAD_BYTES; a file claiming more is damaged, and must not make the
#: reader allocate what it claims.
MAX_CHUNK_BYTES = 64 << 20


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


class RecordingError(Exception):
    """A file that is not a readable blockcopy recording."""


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


#: The metadata keys every session recording carries, in the order they are written.
_SESSION_KEYS = (
    "study",
    "participant",
    "session",
    "trial",
    "trial_name",
    "seed",
    "practice",
    "source",
    "replayed_from",
    "time_scale",
    "epoch_ns",
)


@dataclass(frozen=True)
class SessionMetadata:
    """The ``blockcopy.session`` metadata record of a trial's recording, typed: written by the
    recorder (``source`` ``live`` or ``replay``), the batch simulator (``batch``) and the GAIPAT
    importer (``gaipat``), read by every tool. MCAP metadata are strings: :meth:`to_mcap` and
    :meth:`from_mcap` convert. ``extra``: a source's own keys (GAIPAT's setup, figure, steps, ...).
    """

    participant: str
    session: str = ""
    study: str = ""
    trial: int = 0
    trial_name: str = ""
    #: the trial's game seed (None: the record has none)
    seed: int | None = None
    practice: bool = False
    source: str = ""
    replayed_from: str = ""
    #: session seconds per real second; ``inf`` for the batch simulator
    time_scale: float = 1.0
    epoch_ns: int = 0
    #: the resolved session config as JSON ("" when the source has none)
    config: str = ""
    software_version: str = ""
    extra: dict[str, str] = field(default_factory=dict)

    def to_mcap(self) -> dict[str, str]:
        out = {
            "study": self.study,
            "participant": self.participant,
            "session": self.session,
            "trial": str(self.trial),
            "trial_name": self.trial_name,
            "seed": str(self.seed) if self.seed is not None else "",
            "practice": "true" if self.practice else "false",
            "source": self.source,
            "replayed_from": self.replayed_from,
            "time_scale": str(self.time_scale),
            "epoch_ns": str(self.epoch_ns),
        }
        if self.config:
            out["config"] = self.config
        return {**out, **self.extra}

    @classmethod
    def from_mcap(cls, meta: dict[str, str], path: Path | str = "<recording>") -> SessionMetadata:
        """The typed record; a missing key takes its default, a value that is not what its key
        holds raises :class:`RecordingError` naming the file and the key."""

        def number(key: str, kind: type[int] | type[float], default: float) -> Any:
            text = meta.get(key)
            if text is None:
                return kind(default)
            try:
                return kind(text)
            except ValueError as err:
                raise RecordingError(
                    f"{path}: metadata {SESSION_METADATA} {key} {text!r}: not a number"
                ) from err

        known = {*_SESSION_KEYS, "config", "software_version"}
        return cls(
            participant=meta.get("participant", ""),
            session=meta.get("session", ""),
            study=meta.get("study", ""),
            trial=number("trial", int, 0),
            trial_name=meta.get("trial_name", ""),
            seed=number("seed", int, 0) if meta.get("seed") else None,
            practice=meta.get("practice", "false").lower() == "true",
            source=meta.get("source", ""),
            replayed_from=meta.get("replayed_from", ""),
            time_scale=number("time_scale", float, 1.0),
            epoch_ns=number("epoch_ns", int, 0),
            config=meta.get("config", ""),
            software_version=meta.get("software_version", ""),
            extra={k: v for k, v in meta.items() if k not in known},
        )


@dataclass
class RecordingWriter:
    """Writes one MCAP recording; a context manager. ``close`` twice is harmless.

    ``monotonic_ns`` times the periodic flush (at least every 200 ms of real time, so a crash
    loses less than 250 ms of data).
    """

    path: Path
    session_metadata: SessionMetadata | dict[str, str]
    config_yaml: str | None = None
    chunk_size: int = 256 * 1024
    monotonic_ns: Callable[[], int] = time.monotonic_ns
    stats: dict[str, ChannelStats] = field(default_factory=dict)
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
        self.maybe_flush()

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


def read_metadata(path: Path | str) -> dict[str, dict[str, str]]:
    """The recording's metadata records by name."""
    with open(path, "rb") as f:
        try:
            reader = make_reader(f)
            return {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        except Exception as err:
            raise RecordingError(f"{path}: not a readable MCAP file ({type(err).__name__}: {err})") from err


def read_session_metadata(path: Path | str, required: bool = True) -> SessionMetadata:
    """The recording's ``blockcopy.session`` record, typed; :class:`RecordingError` for a file that
    is not a readable recording, or has no such record when it is ``required`` (else every field
    takes its default)."""
    meta = read_metadata(path)
    if SESSION_METADATA not in meta and required:
        raise RecordingError(f"{path}: no {SESSION_METADATA} metadata: not a blockcopy recording")
    return SessionMetadata.from_mcap(meta.get(SESSION_METADATA, {}), path)


M = TypeVar("M", bound=Message)
StartSource = Literal["game", "launcher", "first_sample"]


def channel_topics(path: Path | str) -> list[str] | None:
    """The recording's channel topics from its summary (``None``: it has no summary)."""
    with open(path, "rb") as f:
        try:
            summary = make_reader(f).get_summary()
        except Exception as err:  # the mcap reader raises many types on corrupt input
            raise RecordingError(f"{path}: not a readable MCAP file ({type(err).__name__}: {err})") from err
    return None if summary is None else [c.topic for c in summary.channels.values()]


@dataclass
class TrialRecording:
    """One trial's recording, read once: its typed metadata and, for each stream asked for, its
    messages (those of the stream's type on the channel ending in ``/<role>/<name>``, whatever
    the session) sorted by ``t_ns`` (events by ``t_ns``, then ``seq``). The only way the tools
    (dataset, statistics, report, replay, calibration) read a trial.

    Read in the order the file holds them (the fast chunk path), then sorted per stream: decoding
    every channel in log-time order took about three times as long.
    """

    path: Path
    topics: dict[Stream[Any], str]
    _messages: dict[Stream[Any], list[Message]]
    _records: dict[Stream[Any], list[RecordedMessage]] | None = None
    _metadata: SessionMetadata | None = None

    @property
    def metadata(self) -> SessionMetadata:
        """The trial's ``blockcopy.session`` record (read when first asked for; defaults without one)."""
        if self._metadata is None:
            self._metadata = read_session_metadata(self.path, required=False)
        return self._metadata

    @classmethod
    def open(
        cls, path: Path | str, streams: Iterable[Stream[Any]], keep_records: bool = False
    ) -> TrialRecording:
        """Read ``streams`` from ``path``; :class:`RecordingError` for a file that is not a
        readable recording or has two channels ending as one of the streams does. With
        ``keep_records``, :meth:`records` also gives each message's log time."""
        path = Path(path)
        wanted = list(dict.fromkeys(streams))
        available = channel_topics(path)
        topics: dict[Stream[Any], str] = {}
        if available is not None:
            for stream in wanted:
                found = [t for t in available if t.endswith(stream.suffix)]
                if len(found) > 1:
                    raise RecordingError(f"{path}: {len(found)} channels end in {stream.suffix}: {found}")
                if found:
                    topics[stream] = found[0]
        by_topic: dict[str, Stream[Any] | None] = {t: s for s, t in topics.items()}
        messages: dict[Stream[Any], list[Message]] = {s: [] for s in wanted}
        records: dict[Stream[Any], list[RecordedMessage]] | None = (
            {s: [] for s in wanted} if keep_records else None
        )
        to_read = list(by_topic) if available is not None else None
        for rec in read_messages(path, to_read, log_time_order=False):
            if rec.key not in by_topic:  # no summary: which stream, if any, is worked out once per topic
                by_topic[rec.key] = next((s for s in wanted if rec.key.endswith(s.suffix)), None)
                if by_topic[rec.key] is not None:
                    topics.setdefault(by_topic[rec.key], rec.key)  # type: ignore[arg-type]
            into = by_topic[rec.key]
            if into is None or not isinstance(rec.message, into.type):
                continue
            messages[into].append(rec.message)
            if records is not None:
                records[into].append(rec)
        for stream, msgs in messages.items():
            by_seq = stream.type.__name__.endswith("Event")
            order = (lambda m: (m.t_ns, m.seq)) if by_seq else (lambda m: m.t_ns)
            msgs.sort(key=order)
            if records is not None:
                records[stream].sort(key=lambda r, o=order: o(r.message))  # type: ignore[misc]
        return cls(path, topics, messages, records)

    def of(self, stream: Stream[M]) -> list[M]:
        """The stream's messages, sorted (empty when the recording has none or it was not read)."""
        return self._messages.get(stream, [])  # type: ignore[return-value]

    def records(self, stream: Stream[Any]) -> list[RecordedMessage]:
        """The stream's messages with their log times (opened with ``keep_records``)."""
        assert self._records is not None, "open the recording with keep_records=True"
        return self._records.get(stream, [])

    def trial_start(self) -> tuple[int, StartSource]:
        """The trial's start: the game's ``trial_start`` event; without one, the launcher's; without
        that, the first message read. ``GAME_EVENTS`` and ``LAUNCHER_EVENTS`` must have been read."""
        sources: tuple[tuple[Stream[Any], StartSource], ...] = (
            (GAME_EVENTS, "game"),
            (LAUNCHER_EVENTS, "launcher"),
        )
        for stream, source in sources:
            starts = [
                m.t_ns for m in self._messages.get(stream, []) if getattr(m, "kind", None) == "trial_start"
            ]
            if starts:
                return starts[0], source
        events = {GAME_EVENTS, LAUNCHER_EVENTS}
        firsts = [msgs[0].t_ns for s, msgs in self._messages.items() if msgs and s not in events]
        return min(firsts, default=0), "first_sample"


def find_recordings(paths: Iterable[Path | str]) -> list[Path]:
    """MCAP files named directly or found recursively under directories, sorted."""
    found: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found.extend(sorted(p.rglob("*.mcap")))
        elif p.exists():
            found.append(p)
        else:
            raise RecordingError(f"{p}: no such file or directory")
    return found


def trial_file_name(index: int, name: str) -> str:
    """The file name of trial ``index`` (from 0) called ``name`` in its session directory."""
    return f"{index:02d}-{name}.mcap"
