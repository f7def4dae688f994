"""MCAP recordings: the one writer and reader that every producer and consumer of files uses.

A recording has a channel per zenoh key (topic = the key), message encoding ``json``, each channel's
schema the message's JSON Schema (encoding ``jsonschema``, name ``blockcopy.<Type>``), zstd chunks,
``log_time`` = receive time and ``publish_time`` = source time (both session-clock ns), ``sequence``
= the message's ``seq``. Metadata records: ``blockcopy.session`` (written at the start) and
``blockcopy.summary`` (at the end: message counts and sequence gaps per channel).

Its parts: :mod:`~runtime.recording.metadata` (the metadata records' names, the typed session
record and reading them), :mod:`~runtime.recording.writer` (writing a file, flushed for crash
safety), :mod:`~runtime.recording.reader` (finding files and reading their messages) and
:mod:`~runtime.recording.trial` (one trial read for the tools, and its file name); the one
exception is in :mod:`~runtime.recording.errors`. Every public name is importable from here.
"""

from runtime.recording.errors import RecordingError
from runtime.recording.metadata import (
    CONFIG_ATTACHMENT,
    SESSION_METADATA,
    SUMMARY_METADATA,
    SessionMetadata,
    read_metadata,
    read_session_metadata,
)
from runtime.recording.reader import (
    ABANDONED_DIR,
    MAX_CHUNK_BYTES,
    RecordedMessage,
    channel_topics,
    find_recordings,
    read_messages,
)
from runtime.recording.trial import StartSource, TrialRecording, trial_file_name
from runtime.recording.writer import FLUSH_INTERVAL_NS, U64_MAX, ChannelStats, RecordingWriter

__all__ = [
    "ABANDONED_DIR",
    "CONFIG_ATTACHMENT",
    "FLUSH_INTERVAL_NS",
    "MAX_CHUNK_BYTES",
    "SESSION_METADATA",
    "SUMMARY_METADATA",
    "U64_MAX",
    "ChannelStats",
    "RecordedMessage",
    "RecordingError",
    "RecordingWriter",
    "SessionMetadata",
    "StartSource",
    "TrialRecording",
    "channel_topics",
    "find_recordings",
    "read_messages",
    "read_metadata",
    "read_session_metadata",
    "trial_file_name",
]
