"""The batch session's stand-in for the bus: it stamps each stream's ``seq`` as a live publisher
does and writes what would travel on zenoh into the open trial's recording, each message
:data:`LATENCY_NS` after its ``t_ns`` (its ``log_time``), in the order a recorder would see them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import msgspec

from runtime import keys
from runtime.config import SessionConfig
from runtime.keys import SessionKeys
from runtime.messages import ClockOffset, Message, SessionEvent, encode
from runtime.recording import RecordingWriter, SessionMetadata
from runtime.scene import SceneBuilder
from runtime.streams import ROLES, Stream, clock_stream

MS = 1_000_000
S = 1_000_000_000
#: Transport delay of every message: its ``log_time`` is ``t_ns`` plus this.
LATENCY_NS = 1 * MS
#: MCAP chunk size of batch recordings (fewer, larger chunks than live: nothing is flushed early).
CHUNK_BYTES = 4 * 1024 * 1024
#: The data streams each role publishes in a simulated session (its ``<role>/clock``
#: measurements name them): what runtime/streams.py declares, less manual play's.
ROLE_STREAMS: dict[str, tuple[Stream[Any], ...]] = {
    r.name: tuple(s for s in r.publishes if s.only is None) for r in ROLES
}


class SimulatedBus:
    """Every stream of one session: ``seq`` numbers, keys, and the open trial's recording."""

    def __init__(self, config: SessionConfig) -> None:
        assert config.session.session_id is not None
        self.config = config
        self._keys = SessionKeys(config.session.session_id)
        self._seq: dict[str, int] = {}
        self._key_cache: dict[Stream[Any], str] = {}
        self._order = 0
        self._buffer: list[tuple[int, int, str, Message]] = []
        self.writer: RecordingWriter | None = None

    @property
    def recording(self) -> bool:
        """Whether a trial's file is open (samples between trials are numbered, not written)."""
        return self.writer is not None

    def key(self, stream: Stream[Any]) -> str:
        key = self._key_cache.get(stream)
        if key is None:
            key = self._key_cache[stream] = self._keys.data(*stream)
        return key

    def publish(self, stream: Stream[Any], msg: Message) -> Message:
        """Stamp the stream's next ``seq`` (as a live publisher does) and queue it for the file."""
        key = self.key(stream)
        seq = self._seq.get(key, 0)
        self._seq[key] = seq + 1
        stamped = msgspec.structs.replace(msg, seq=seq)
        self.queue(key, stamped)
        return stamped

    def next_seq(self, stream: Stream[Any], n: int) -> int:
        """Take ``n`` sequence numbers of ``stream`` at once; returns the first."""
        key = self.key(stream)
        first = self._seq.get(key, 0)
        self._seq[key] = first + n
        return first

    def queue(self, key: str, msg: Message) -> None:
        """``msg``, already stamped, for the open file (dropped between trials)."""
        if self.writer is not None:
            self._order += 1
            self._buffer.append((msg.t_ns + LATENCY_NS, self._order, key, msg))

    def flush(self) -> None:
        """Write what is queued, in ``log_time`` order."""
        writer = self.writer
        if writer is not None:
            self._buffer.sort(key=lambda item: (item[0], item[1]))
            for log_ns, _, key, msg in self._buffer:
                writer.write_raw(key, type(msg).__name__, encode(msg), log_ns, msg)
        self._buffer.clear()

    def open(self, path: Path, metadata: SessionMetadata) -> None:
        """Start recording a trial into ``path``."""
        cfg = self.config
        self.writer = RecordingWriter(
            path,
            metadata,
            config_yaml=cfg.to_yaml(),
            chunk_size=CHUNK_BYTES,
            monotonic_ns=lambda: 0,
            scene=SceneBuilder.for_config(cfg),
        )

    def close(self) -> RecordingWriter:
        """Finish the open trial's file; returns its writer (for its statistics)."""
        writer = self.writer
        assert writer is not None
        self.flush()
        writer.close()
        self.writer = None
        return writer

    def clock_offsets(self, t_ns: int) -> None:
        """Every role's clock measurement, as each role's bus publishes it: in one process there is
        one clock, so every offset and round trip is 0."""
        for role in self.config.roles.enabled():
            own = clock_stream(role)
            published = sorted(self.key(k) for k in (*ROLE_STREAMS.get(role, ()), own))
            self.publish(
                own,
                ClockOffset(
                    t_ns=t_ns,
                    role=role,
                    host="batch",
                    offset_ns=0,
                    previous_offset_ns=0,
                    rtt_ns=0,
                    keys=published,
                ),
            )

    def session_event(self, t_ns: int, kind: str, detail: str = "") -> None:
        self.publish(keys.LAUNCHER_EVENTS, SessionEvent(t_ns=t_ns, kind=kind, detail=detail))  # type: ignore[arg-type]
