"""One trial read once (``TrialRecording``), from real MCAP files: its typed metadata, each stream on
the channel ending as it does whatever the session, the stream's messages sorted, the trial's start,
and a clear error for a file that is not a readable recording."""

from __future__ import annotations

import math
import re
from dataclasses import replace
from pathlib import Path
from typing import Any

import msgspec
import pytest
from mcap.reader import make_reader
from mcap.writer import IndexType, Writer

from runtime.keys import SessionKeys
from runtime.messages import GameEvent, GazeRay, Message, ScreenGaze, SessionEvent
from runtime.recording import (
    RecordedMessage,
    RecordingError,
    RecordingWriter,
    SessionMetadata,
    TrialRecording,
    read_session_metadata,
    trial_file_name,
)
from runtime.streams import (
    FUSION_GAZE,
    FUSION_TIP,
    GAME_EVENTS,
    GAME_STATE,
    HANDLE_EVENTS,
    LAUNCHER_EVENTS,
    Stream,
)
from tests.support.bad_files import foreign_mcap, write_bad_file
from tests.support.samples import sample_message

KEYS = SessionKeys("S7")
META = SessionMetadata(
    participant="P03",
    session="S7",
    study="blockcopy",
    trial=2,
    trial_name="trial3",
    seed=11,
    source="batch",
    time_scale=math.inf,
    epoch_ns=5,
    extra={"setup": "remote"},
)


def gaze(seq: int, t_ns: int) -> ScreenGaze:
    return msgspec.structs.replace(sample_message(ScreenGaze), seq=seq, t_ns=t_ns)


def event(seq: int, t_ns: int, kind: str = "pick") -> GameEvent:
    return msgspec.structs.replace(sample_message(GameEvent), seq=seq, t_ns=t_ns, kind=kind)


def launcher_event(seq: int, t_ns: int, kind: str) -> SessionEvent:
    return SessionEvent(t_ns=t_ns, seq=seq, kind=kind)


def write(path: Path, messages: list[tuple[str, Message]], chunk_size: int = 256 * 1024) -> Path:
    """A recording of ``messages`` (key, message) in that order, each logged 1 ms after its ``t_ns``."""
    with RecordingWriter(path, META, chunk_size=chunk_size) as writer:
        for key, msg in messages:
            writer.write(key, msg, msg.t_ns + 1_000_000)
    return path


def without_summary(src: Path, dst: Path) -> Path:
    """The same metadata and messages, with no summary section (a reader finds no channel list)."""
    with src.open("rb") as f, dst.open("wb") as out:
        reader = make_reader(f)
        writer = Writer(
            out,
            index_types=IndexType.NONE,
            repeat_channels=False,
            repeat_schemas=False,
            use_statistics=False,
            use_summary_offsets=False,
        )
        writer.start()
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for schema, channel, m in reader.iter_messages(log_time_order=False):
            assert schema is not None
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id]
                )
            writer.add_message(channels[channel.id], m.log_time, m.data, m.publish_time, m.sequence)
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, dict(record.metadata))
        writer.finish()
    with dst.open("rb") as f:
        assert make_reader(f).get_summary() is None
    return dst


def fields_but_version(meta: SessionMetadata) -> SessionMetadata:
    return replace(meta, software_version="")


def test_the_metadata_is_the_session_record_typed(tmp_path: Path) -> None:
    path = write(tmp_path / "t.mcap", [])
    trial = TrialRecording.open(str(path), [])
    assert trial.path == path
    assert trial.metadata.software_version  # the writer adds it
    assert fields_but_version(trial.metadata) == META


@pytest.mark.parametrize("summary", [True, False], ids=["with summary", "without summary"])
def test_each_stream_is_read_from_the_channel_ending_as_it_does_whatever_the_session(
    tmp_path: Path, summary: bool
) -> None:
    gaze_key, events_key, handle_key = (KEYS.data(*s) for s in (FUSION_GAZE, GAME_EVENTS, HANDLE_EVENTS))
    written = [
        (gaze_key, gaze(0, 100)),
        (events_key, event(0, 150)),
        (handle_key, sample_message(HANDLE_EVENTS.type)),
        (gaze_key, gaze(1, 200)),
    ]
    path = write(tmp_path / "t.mcap", written)
    if not summary:
        path = without_summary(path, tmp_path / "no-summary.mcap")
    trial = TrialRecording.open(path, [FUSION_GAZE, GAME_EVENTS, FUSION_TIP])
    assert trial.topics == {FUSION_GAZE: gaze_key, GAME_EVENTS: events_key}  # no tip channel
    assert trial.of(FUSION_GAZE) == [gaze(0, 100), gaze(1, 200)]
    assert trial.of(GAME_EVENTS) == [event(0, 150)]
    assert trial.of(FUSION_TIP) == []  # asked for, not recorded
    assert trial.of(HANDLE_EVENTS) == []  # recorded, not asked for
    assert fields_but_version(trial.metadata) == META


def test_a_streams_messages_are_sorted_by_time_and_events_by_time_then_seq(tmp_path: Path) -> None:
    gaze_key, events_key = KEYS.data(*FUSION_GAZE), KEYS.data(*GAME_EVENTS)
    written: list[tuple[str, Message]] = [
        (gaze_key, gaze(0, 300)),
        (gaze_key, gaze(1, 100)),
        (gaze_key, gaze(2, 200)),
        (events_key, event(5, 50, "place")),
        (events_key, event(4, 50, "pick")),
        (events_key, event(3, 40, "rotate")),
    ]
    path = write(tmp_path / "t.mcap", written, chunk_size=64)  # many chunks
    trial = TrialRecording.open(path, [FUSION_GAZE, GAME_EVENTS], keep_records=True)
    assert [(m.t_ns, m.seq) for m in trial.of(FUSION_GAZE)] == [(100, 1), (200, 2), (300, 0)]
    assert [(m.t_ns, m.seq) for m in trial.of(GAME_EVENTS)] == [(40, 3), (50, 4), (50, 5)]
    # the records come in the same order as the messages
    assert [r.message for r in trial.records(GAME_EVENTS)] == trial.of(GAME_EVENTS)
    assert [r.message for r in trial.records(FUSION_GAZE)] == trial.of(FUSION_GAZE)


def test_a_value_written_is_read_back_equal_with_its_log_time(tmp_path: Path) -> None:
    streams: list[Stream[Any]] = [FUSION_GAZE, GAME_STATE, GAME_EVENTS]
    written: dict[Stream[Any], list[Message]] = {
        s: [msgspec.structs.replace(sample_message(s.type), seq=i, t_ns=1_000 * (i + 1)) for i in range(3)]
        for s in streams
    }
    path = tmp_path / "t.mcap"
    write(path, [(KEYS.data(*s), written[s][i]) for i in range(3) for s in streams])  # interleaved
    trial = TrialRecording.open(path, streams, keep_records=True)
    for s in streams:
        assert trial.of(s) == written[s]
        assert trial.records(s) == [
            RecordedMessage(KEYS.data(*s), m, m.t_ns + 1_000_000, m.t_ns, m.seq) for m in written[s]
        ]


def test_a_message_of_another_type_on_a_streams_channel_is_not_taken(tmp_path: Path) -> None:
    key = KEYS.data(*FUSION_GAZE)
    path = write(tmp_path / "t.mcap", [(key, sample_message(GazeRay))])
    trial = TrialRecording.open(path, [FUSION_GAZE])
    assert trial.topics == {FUSION_GAZE: key}
    assert trial.of(FUSION_GAZE) == []


def test_two_channels_ending_as_one_stream_is_an_error_naming_the_file_and_the_channels(
    tmp_path: Path,
) -> None:
    first, second = SessionKeys("A").data(*FUSION_GAZE), SessionKeys("B").data(*FUSION_GAZE)
    path = write(tmp_path / "two.mcap", [(first, gaze(0, 1)), (second, gaze(0, 2))])
    with pytest.raises(RecordingError, match=re.escape(f"{path}: 2 channels end in /fusion/gaze: ")) as err:
        TrialRecording.open(path, [FUSION_GAZE])
    assert first in str(err.value) and second in str(err.value)
    assert TrialRecording.open(path, [GAME_EVENTS]).topics == {}  # a stream not asked for is no error


@pytest.mark.parametrize("kind", ["empty", "text", "random bytes", "cut in half"])
def test_a_file_that_is_not_mcap_is_a_recording_error_naming_it(tmp_path: Path, kind: str) -> None:
    good = write(tmp_path / "good.mcap", [(KEYS.data(*FUSION_GAZE), gaze(i, i)) for i in range(500)], 1024)
    path = tmp_path / "trial.mcap"
    write_bad_file(path, kind, good)
    with pytest.raises(RecordingError, match=f"^{re.escape(str(path))}: not a readable MCAP file"):
        TrialRecording.open(path, [FUSION_GAZE])


@pytest.mark.parametrize(
    ("kind", "error"), [("missing", FileNotFoundError), ("directory", IsADirectoryError)]
)
def test_a_missing_file_or_a_directory_is_the_os_error_naming_it(
    tmp_path: Path, kind: str, error: type[OSError]
) -> None:
    """(An ``OSError``, not a :class:`RecordingError`: the tools report the two apart.)"""
    path = tmp_path / "trial.mcap"
    write_bad_file(path, kind, tmp_path / "unused.mcap")
    with pytest.raises(error) as err:
        TrialRecording.open(path, [FUSION_GAZE])
    assert err.value.filename == str(path)


def test_another_programs_mcap_reads_as_a_trial_without_streams_or_session_record(tmp_path: Path) -> None:
    """Nothing in it is ours: no stream's channel, every metadata field its default. A tool that
    needs a blockcopy recording asks for the session record with ``read_session_metadata``."""
    path = tmp_path / "theirs.mcap"
    foreign_mcap(path)
    trial = TrialRecording.open(path, [FUSION_GAZE, GAME_EVENTS])
    assert trial.topics == {}
    assert trial.of(FUSION_GAZE) == [] and trial.of(GAME_EVENTS) == []
    assert trial.metadata == SessionMetadata(participant="")
    with pytest.raises(RecordingError, match=f"^{re.escape(str(path))}: no blockcopy.session metadata"):
        read_session_metadata(path)


@pytest.mark.parametrize(
    ("game_start", "launcher_start", "expected"),
    [
        (True, True, (500, "game")),
        (False, True, (400, "launcher")),
        (False, False, (300, "first_sample")),
    ],
)
def test_the_trial_starts_at_the_games_start_else_the_launchers_else_the_first_sample(
    tmp_path: Path, game_start: bool, launcher_start: bool, expected: tuple[int, str]
) -> None:
    events_key, launcher_key = KEYS.data(*GAME_EVENTS), KEYS.data(*LAUNCHER_EVENTS)
    written: list[tuple[str, Message]] = [
        (events_key, event(0, 200, "rotate")),  # events are not samples: never the first sample
        (launcher_key, launcher_event(0, 250, "session_start")),
        (KEYS.data(*FUSION_GAZE), gaze(0, 300)),
    ]
    if launcher_start:
        written.append((launcher_key, launcher_event(1, 400, "trial_start")))
    if game_start:
        written.append((events_key, event(1, 500, "trial_start")))
    path = write(tmp_path / "t.mcap", written)
    trial = TrialRecording.open(path, [GAME_EVENTS, LAUNCHER_EVENTS, FUSION_GAZE])
    assert trial.trial_start() == expected


def test_a_trial_with_no_messages_starts_at_zero(tmp_path: Path) -> None:
    trial = TrialRecording.open(write(tmp_path / "t.mcap", []), [GAME_EVENTS, LAUNCHER_EVENTS, FUSION_GAZE])
    assert trial.trial_start() == (0, "first_sample")


def test_a_trials_file_name_is_its_index_from_zero_and_its_name() -> None:
    assert trial_file_name(0, "practice") == "00-practice.mcap"
    assert trial_file_name(12, "trial3") == "12-trial3.mcap"
