"""A message MCAP cannot hold is refused whole: the writer raises a RecordingError and the file stays
a valid recording of everything else."""

from __future__ import annotations

from pathlib import Path

import msgspec
import pytest

from runtime.messages import ScreenGaze
from runtime.recording import RecordingError, RecordingWriter, read_messages, read_metadata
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
