"""One trial's recording read once (:class:`TrialRecording`: typed metadata, each stream's
messages sorted, the trial's start), the way every tool reads a trial, and the file name a trial
gets in its session directory (:func:`trial_file_name`)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, TypeVar

from runtime.messages import Message
from runtime.recording.errors import RecordingError
from runtime.recording.metadata import SessionMetadata, read_session_metadata
from runtime.recording.reader import RecordedMessage, channel_topics, read_messages
from runtime.streams import GAME_EVENTS, LAUNCHER_EVENTS, Stream

M = TypeVar("M", bound=Message)
StartSource = Literal["game", "launcher", "first_sample"]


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


def trial_file_name(index: int, name: str) -> str:
    """The file name of trial ``index`` (from 0) called ``name`` in its session directory."""
    return f"{index:02d}-{name}.mcap"
