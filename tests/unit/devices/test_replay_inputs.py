"""`blockcopy replay` on files that are not what they claim, and on recordings that ask for too much:
a bad file is exit 2 with the reason, never a traceback or a session; a recording's config never
chooses where the replay writes or what it binds."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from blockcopy.cli import main as cli_main
from blockcopy.replay import replay_config
from blockcopy.simulate import run_study, study_jobs
from devices.replay import ReplayError
from runtime.config import BusSection, SessionSection, load_config_text
from tests.support.bad_files import KINDS, write_bad_file

#: A short simulated trial whose config names paths and endpoints of the host that recorded it.
THEIRS = """
session: {output_dir: /srv/theirs/recordings}
game: {rows: 2, cols: 4, pre_completed: 4, screenshot: /srv/theirs/last-frame.png}
bus:
  listen: tcp/0.0.0.0:7447
  connect: [tcp/203.0.113.9:7447]
  multicast_scouting: true
roles:
  recorder:
  game: {launch: remote}
  optitrack:
  eyetracker:
  handle:
  fusion: {restart: on-failure}
  participant:
"""


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("theirs")
    run_study(study_jobs(load_config_text(THEIRS, "theirs.yaml"), 1, 1, 0, False, out), 1, lambda _: None)
    (path,) = out.rglob("*.mcap")
    return path


@pytest.mark.parametrize("kind", KINDS)
def test_a_file_that_is_no_recording_is_exit_2_with_the_reason(
    kind: str, recording: Path, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    path = tmp_path / "trial.mcap"
    write_bad_file(path, kind, recording)
    out = tmp_path / "out"
    assert cli_main(["replay", str(path), "--out", str(out)]) == 2
    assert f"replay: {path}: " in caplog.text
    assert not out.exists()  # no session was started


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_cut_or_spoiled_recording_is_a_replay_error(
    data: st.DataObject, recording: Path, tmp_path: Path
) -> None:
    whole = recording.read_bytes()
    cut = data.draw(st.integers(0, len(whole) - 1), label="cut at")
    spoiled = bytearray(whole[:cut])
    if cut and data.draw(st.booleans(), label="flip a byte too"):
        spoiled[data.draw(st.integers(0, cut - 1), label="at")] ^= 0xFF
    path = tmp_path / "spoiled.mcap"
    path.write_bytes(bytes(spoiled))
    with pytest.raises(ReplayError, match=str(path)):
        replay_config(path, 1.0)


def test_the_recording_chooses_no_path_and_no_endpoint(recording: Path) -> None:
    config = replay_config(recording, 1.0)
    assert config.session.output_dir == SessionSection().output_dir
    assert config.game.screenshot is None
    assert config.bus == BusSection()
    assert {config.roles.supervision(r).launch for r in config.roles.enabled()} == {"local"}
    # what the trial was is kept: its game rules and the roles' other settings
    assert (config.game.rows, config.game.cols) == (2, 4)
    assert config.roles.fusion is not None and config.roles.fusion.restart == "on-failure"


def test_the_command_line_chooses_them(recording: Path) -> None:
    config = replay_config(recording, 2.0, "mine", ["tcp/127.0.0.1:7448"], "shots/mine.png")
    assert config.session.session_id == "mine"
    assert config.game.screenshot == "shots/mine.png"
    assert config.bus == BusSection(connect=["tcp/127.0.0.1:7448"])
