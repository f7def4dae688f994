"""The docs' scene picture: drawn from a real recording's /scene/update messages."""

from __future__ import annotations

from pathlib import Path

import pytest

from runtime.config import load_config_text
from runtime.messages import GameObject, GameState
from runtime.recording import RecordingWriter
from runtime.scene import SceneBuilder
from viewer.snapshot import main, scene_updates


def state(t_ns: int) -> GameState:
    piece = GameObject(id="stock/0", kind="stock", block_type=0, orientation=1, x_mm=80, y_mm=160, size_mm=65)
    return GameState(
        t_ns=t_ns,
        trial=0,
        running=True,
        objects=[piece],
        held=None,
        gripper="open",
        gripper_progress=0.0,
        tip_x_mm=100.0,
        tip_y_mm=150.0,
        placed=0,
        to_place=19,
    )


def test_a_recording_drawn_to_png(tmp_path: Path) -> None:
    path = tmp_path / "t.mcap"
    scene = SceneBuilder.for_config(load_config_text("{}", "<t>"))
    with RecordingWriter(path, {"session": "s"}, scene=scene) as writer:
        for i in range(30):
            writer.write("bc/s/game/state", state(i * 33_000_000), log_time_ns=i * 33_000_000)
    updates = scene_updates(path)
    assert len(updates) == 10  # 1 s of states at 10 Hz
    out = tmp_path / "scene.png"
    assert main([str(path), str(out), "--at", "0.5"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 5000


def test_a_recording_without_a_scene_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "empty.mcap"
    with RecordingWriter(path, {"session": "s"}):
        pass
    with pytest.raises(SystemExit):
        main([str(path), str(tmp_path / "x.png")])
