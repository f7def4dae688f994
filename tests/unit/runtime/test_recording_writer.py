"""A message MCAP cannot hold is refused whole: the writer raises a RecordingError and the file stays
a valid recording of everything else."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import msgspec
import pytest

from runtime.messages import ScreenGaze
from runtime.recording import (
    RecordingError,
    RecordingWriter,
    SessionMetadata,
    read_messages,
    read_metadata,
    read_session_metadata,
)
from tests.support.samples import sample_message

KEY = "bc/s/fusion/gaze"


@pytest.mark.parametrize(
    ("field", "value", "log_time_ns"),
    [("seq", 2**32, 10), ("seq", -1, 10), ("t_ns", 2**64, 10), ("t_ns", 5, 2**64)],
)
def test_a_message_mcap_cannot_hold_is_refused_and_the_file_stays_valid(
    tmp_path: Path, field: str, value: int, log_time_ns: int
) -> None:
    good = sample_message(ScreenGaze)
    bad = msgspec.structs.replace(good, **{field: value})  # constructing does not check bounds
    path = tmp_path / "t.mcap"
    with RecordingWriter(path, {"participant": "P01"}, chunk_size=64) as writer:
        writer.write(KEY, msgspec.structs.replace(good, seq=0), 5)
        with pytest.raises(RecordingError, match=f"{KEY}.*{value}"):
            writer.write(KEY, bad, log_time_ns)
        writer.write(KEY, msgspec.structs.replace(good, seq=1), 20)
    assert [r.message.seq for r in read_messages(path)] == [0, 1]
    assert [r.message.seq for r in read_messages(path, log_time_order=False)] == [0, 1]
    assert read_metadata(path)["blockcopy.summary"]["total_messages"] == "2"


def test_session_metadata_round_trips_through_a_recording(tmp_path: Path) -> None:
    meta = SessionMetadata(
        participant="P01",
        session="S1",
        study="blockcopy",
        trial=2,
        trial_name="trial3",
        seed=77,
        practice=True,
        source="live",
        time_scale=10.0,
        epoch_ns=123,
        config='{"a": 1}',
        extra={"setup": "remote"},
    )
    path = tmp_path / "t.mcap"
    with RecordingWriter(path, meta):
        pass
    got = read_session_metadata(path)
    assert got.software_version  # the writer adds it
    assert fields_but_version(got) == fields_but_version(meta)
    with pytest.raises(RecordingError, match="trial 'x': not a number"):
        SessionMetadata.from_mcap({"participant": "P", "trial": "x"}, "f.mcap")
    assert SessionMetadata.from_mcap({"participant": "P"}).seed is None  # a record without a seed


def fields_but_version(meta: SessionMetadata) -> dict[str, object]:
    fields = asdict(meta)
    fields.pop("software_version")
    return fields
