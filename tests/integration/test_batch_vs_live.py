"""A live recording and a batch recording of the same config have the same channels, schemas and
metadata keys: `blockcopy run configs/ci.yaml` as a real subprocess against the batch simulator."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from blockcopy.simulate import run_study, study_jobs
from runtime.config import load_config
from runtime.recording import read_metadata

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def channels(path: Path) -> dict[str, tuple[str, bytes]]:
    """Topic suffix (after ``bc/<session>/``) → (schema name, schema bytes)."""
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return {
        c.topic.split("/", 2)[2]: (summary.schemas[c.schema_id].name, summary.schemas[c.schema_id].data)
        for c in summary.channels.values()
    }


def test_batch_recording_has_the_live_channels_schemas_and_metadata(tmp_path: Path) -> None:
    live_out, batch_out = tmp_path / "live", tmp_path / "batch"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "blockcopy.cli",
            "run",
            "configs/ci.yaml",
            "--out",
            str(live_out),
            "--no-view",
        ],
        capture_output=True,
        text=True,
        timeout=180,
        cwd=REPO,
        env=dict(os.environ, SDL_VIDEODRIVER="dummy"),
    )
    assert result.returncode == 0, result.stderr[-3000:]
    run_study(study_jobs(load_config(REPO / "configs/ci.yaml"), 1, 1, 0, False, batch_out), 1, lambda d: None)
    (live,) = live_out.rglob("*.mcap")
    (batch,) = batch_out.rglob("*.mcap")
    assert channels(batch) == channels(live)
    core = {
        "optitrack/pose",
        "eyetracker/gaze",
        "fusion/gaze",
        "fusion/tip",
        "game/state",
        "game/events",
        "handle/events",
        "participant/gaze",
        "participant/tip",
        "participant/handle",
        "launcher/events",
    }
    assert core <= channels(live).keys()
    live_meta, batch_meta = read_metadata(live), read_metadata(batch)
    assert live_meta.keys() == batch_meta.keys()
    for name in live_meta:
        assert live_meta[name].keys() == batch_meta[name].keys(), name
    assert live_meta["blockcopy.session"]["source"] == "live"
    assert batch_meta["blockcopy.session"]["source"] == "batch"
    assert batch.relative_to(batch_out).parts[-1] == live.relative_to(live_out).parts[-1] == "00-trial1.mcap"
