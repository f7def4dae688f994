"""`blockcopy recover` on a real recording cut anywhere: every cut salvages a valid MCAP file holding a
prefix of the messages, or exits 2 with one line; it never writes over an input or an existing file
(unless --force), and leaves no temporary file behind."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader, breakup_chunk

from blockcopy.cli import main as cli_main
from blockcopy.simulate import run_study, study_jobs
from recorder.recover import RECOVERY_METADATA
from recorder.role import recover_unfinished
from runtime.config import load_config_text
from runtime.recording import read_messages, read_metadata

Record = tuple[str, int, bytes]  # topic, log time, data


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short simulated trial, as `blockcopy simulate` writes it."""
    out = tmp_path_factory.mktemp("sim")
    config = load_config_text("game: {rows: 2, cols: 4, pre_completed: 4}", "short.yaml")
    run_study(study_jobs(config, 1, 1, 0, False, out), 1, lambda _: None)
    (path,) = out.rglob("*.mcap")
    return path


def messages(path: Path) -> list[Record]:
    """Every message in file order, read by the mcap library from the file's summary and index."""
    with path.open("rb") as f:
        reader = make_reader(f)
        assert reader.get_summary() is not None
        return [(c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages(log_time_order=False)]


@pytest.fixture(scope="module")
def original(recording: Path) -> list[Record]:
    return messages(recording)


@pytest.fixture(scope="module")
def chunk_ends(recording: Path) -> list[tuple[int, int]]:
    """(offset where each chunk ends, messages in it and every chunk before it)."""
    ends, total = [], 0
    with recording.open("rb") as f:
        for record in StreamReader(f, emit_chunks=True).records:
            if isinstance(record, Chunk):
                total += sum(isinstance(r, McapMessage) for r in breakup_chunk(record))
                ends.append((f.tell(), total))
    assert len(ends) >= 2
    return ends


def leftovers(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir() if p.name.endswith(".tmp"))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
@example(data=None)  # the cuts that once died with struct.error or left a .tmp
def test_a_cut_anywhere_salvages_a_prefix_or_exits_2(
    data: st.DataObject | None,
    recording: Path,
    original: list[Record],
    chunk_ends: list[tuple[int, int]],
    tmp_path_factory: pytest.TempPathFactory,
    capsys: pytest.CaptureFixture[str],
) -> None:
    whole = recording.read_bytes()
    cuts = [0, 4, 8, 9, 20, 100, len(whole) // 3, len(whole) - 1] if data is None else []
    if data is not None:
        cuts.append(data.draw(st.integers(0, len(whole) - 1), label="cut at"))
    for cut in cuts:
        d = tmp_path_factory.mktemp("cut")
        source, out = d / "trial.mcap", d / "trial.recovered.mcap"
        source.write_bytes(whole[:cut])
        status = cli_main(["recover", str(source)])
        err = capsys.readouterr().err.splitlines()
        assert source.read_bytes() == whole[:cut]
        assert leftovers(d) == []
        if status == 2:
            assert len(err) == 1 and err[0].startswith("blockcopy: recover: "), err
            assert not out.exists()
            continue
        assert status == 0, err
        salvaged = messages(out)
        assert salvaged == original[: len(salvaged)]
        whole_chunks = max((n for end, n in chunk_ends if end <= cut), default=0)
        assert len(salvaged) >= whole_chunks  # every chunk the cut left whole, and maybe more
        # every message valid against its schema (read_messages reads ours, not the Foxglove scene's)
        ours = [r for r in salvaged if not r[0].startswith("/scene/")]
        assert len(list(read_messages(out))) == len(ours)
        with out.open("rb") as f:
            names = [m.name for m in make_reader(f).iter_metadata()]
        assert RECOVERY_METADATA in names


def test_a_cut_inside_a_chunk_keeps_the_records_before_the_cut(
    recording: Path, original: list[Record], chunk_ends: list[tuple[int, int]], tmp_path: Path
) -> None:
    (first_end, in_first), (second_end, _) = chunk_ends[:2]
    whole = recording.read_bytes()
    for cut, at_least in ((first_end // 2, 1), ((first_end + second_end) // 2, in_first + 1)):
        source, out = tmp_path / f"cut{cut}.mcap", tmp_path / f"cut{cut}.recovered.mcap"
        source.write_bytes(whole[:cut])
        assert cli_main(["recover", str(source)]) == 0
        salvaged = messages(out)
        assert len(salvaged) >= at_least and salvaged == original[: len(salvaged)]


def test_a_whole_recording_comes_back_whole(recording: Path, original: list[Record], tmp_path: Path) -> None:
    out = tmp_path / "whole.mcap"
    assert cli_main(["recover", str(recording), "--out", str(out)]) == 0
    assert messages(out) == original


def test_the_input_is_never_the_output(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source = tmp_path / "trial.mcap"
    source.write_bytes(recording.read_bytes())
    for out in (source, tmp_path / "." / "trial.mcap"):
        assert cli_main(["recover", str(source), "--out", str(out), "--force"]) == 2
    link = tmp_path / "link.mcap"
    link.hardlink_to(source)
    assert cli_main(["recover", str(source), "--out", str(link), "--force"]) == 2
    assert source.read_bytes() == recording.read_bytes()
    assert "is the recording being recovered" in capsys.readouterr().err
    assert leftovers(tmp_path) == []


def test_one_out_for_two_inputs_is_refused_before_anything(recording: Path, tmp_path: Path) -> None:
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    a.write_bytes(recording.read_bytes())
    b.write_bytes(recording.read_bytes()[:1000])
    assert cli_main(["recover", str(a), str(b), "--out", str(tmp_path / "out.mcap")]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mcap", "b.mcap"]


@pytest.mark.parametrize("second", ["a.mcap", "a.recovered.mcap"])
def test_outputs_that_collide_are_refused_before_anything(
    second: str, recording: Path, tmp_path: Path
) -> None:
    a = tmp_path / "a.mcap"
    a.write_bytes(recording.read_bytes())
    if second != "a.mcap":  # a.mcap twice, or a second input where a.mcap's output would go
        (tmp_path / second).write_bytes(recording.read_bytes())
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert cli_main(["recover", str(a), str(tmp_path / second)]) == 2
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_an_existing_output_is_kept_unless_forced(
    recording: Path, original: list[Record], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source, out = tmp_path / "trial.mcap", tmp_path / "trial.recovered.mcap"
    source.write_bytes(recording.read_bytes())
    out.write_bytes(b"someone's notes")
    assert cli_main(["recover", str(source)]) == 2
    assert out.read_bytes() == b"someone's notes"
    assert "exists; remove it or pass --force" in capsys.readouterr().err
    assert cli_main(["recover", str(source), "--force"]) == 0
    assert messages(out) == original
    assert leftovers(tmp_path) == []


def test_a_failure_after_writing_leaves_no_temporary_file(recording: Path, tmp_path: Path) -> None:
    source, out = tmp_path / "trial.mcap", tmp_path / "taken"
    source.write_bytes(recording.read_bytes())
    out.mkdir()
    (out / "keep").write_text("a directory cannot be replaced by a file")
    assert cli_main(["recover", str(source), "--out", str(out), "--force"]) == 2
    assert leftovers(tmp_path) == [] and (out / "keep").exists()


def test_a_missing_input_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(["recover", str(tmp_path / "gone.mcap")]) == 2
    assert (
        capsys.readouterr().err
        == f"blockcopy: recover: {tmp_path / 'gone.mcap'}: No such file or directory\n"
    )


def test_a_recovery_cut_short_by_a_crash_is_done_again_at_restart(recording: Path, tmp_path: Path) -> None:
    """A recorder restarted on a loaded machine was killed while recovering its predecessor's file:
    the original had become ``<name>.partial``, ``<name>`` did not exist yet, and a temporary file
    was left. The next start recovers it and removes the dead recorder's temporary file."""
    data = recording.read_bytes()
    (tmp_path / "00-trial1.mcap.partial").write_bytes(data[: len(data) // 2])
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".00-trial1.mcap.{dead.pid}-0badc0de.tmp"
    stale.write_bytes(data[:100])
    assert recover_unfinished(tmp_path) == [tmp_path / "00-trial1.mcap"]
    assert RECOVERY_METADATA in read_metadata(tmp_path / "00-trial1.mcap")
    assert 0 < len(list(read_messages(tmp_path / "00-trial1.mcap"))) < len(list(read_messages(recording)))
    assert leftovers(tmp_path) == []
    assert recover_unfinished(tmp_path) == []  # done once
