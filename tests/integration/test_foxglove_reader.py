"""Our recordings open in Foxglove's own MCAP reader, and every message matches its channel's schema.

Writes real recordings with :class:`runtime.recording.RecordingWriter` and runs
``node tools/mcap-check/check.mjs`` on them: @mcap/core's McapIndexedReader with a wasm zstd
decompressor and ajv's draft 2020-12 validator, none of it sharing code with our Python side.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

import pytest

from runtime.keys import EYETRACKER_GAZE, GAME_STATE, OPTITRACK_POSE, SessionKeys
from runtime.messages import GameObject, GameState, GazeRay, HeldPiece, RigidBodyPose
from runtime.recording import RecordingWriter

REPO = Path(__file__).resolve().parents[2]
CHECK_DIR = REPO / "tools" / "mcap-check"
CHECK_SCRIPT = CHECK_DIR / "check.mjs"
NODE = shutil.which("node")
KEYS = SessionKeys("foxglove-check")
GAZE_KEY = KEYS.data(*EYETRACKER_GAZE)
STATE_KEY = KEYS.data(*GAME_STATE)
POSE_KEY = KEYS.data(*OPTITRACK_POSE)

pytestmark = [
    pytest.mark.skipif(NODE is None, reason="node is not on PATH: cannot run the Foxglove MCAP reader"),
    pytest.mark.skipif(
        not (CHECK_DIR / "node_modules").is_dir(),
        reason="tools/mcap-check/node_modules is missing: run `npm ci` in tools/mcap-check (make test does)",
    ),
]


def gaze(seq: int, valid: bool) -> GazeRay:
    t_ns = 1_000_000_000 + seq * 13_333_333
    if not valid:
        return GazeRay(
            t_ns=t_ns, seq=seq, device_t_ns=t_ns - 5_000, origin_mm=None, direction=None, valid=False
        )
    return GazeRay(
        t_ns=t_ns,
        seq=seq,
        device_t_ns=t_ns - 5_000,
        origin_mm=(10.5, -3.25, 600.0),
        direction=(0.0, 0.1, -0.995),
        valid=True,
        pupil_mm=3.4,
    )


def game_state(seq: int) -> GameState:
    objects = [
        GameObject(
            id="stock-0", kind="stock", block_type=1, orientation=2, x_mm=20.0, y_mm=30.0, size_mm=25.0
        ),
        GameObject(
            id="cell-3",
            kind="cell",
            block_type=3,
            orientation=0,
            x_mm=200.0,
            y_mm=90.5,
            size_mm=25.0,
            complete=True,
        ),
        GameObject(
            id="stock-1",
            kind="stock",
            block_type=0,
            orientation=1,
            x_mm=20.0,
            y_mm=60.0,
            size_mm=25.0,
            present=False,
        ),
    ]
    return GameState(
        t_ns=1_000_000_000 + seq * 16_666_667,
        seq=seq,
        trial=2,
        running=True,
        objects=objects,
        held=HeldPiece(block_type=0, orientation=1, from_id="stock-1") if seq % 2 else None,
        gripper="closed" if seq % 2 else "open",
        gripper_progress=1.0,
        tip_x_mm=150.25 if seq % 3 else None,
        tip_y_mm=80.0 if seq % 3 else None,
        placed=1,
        to_place=4,
        highlight_id="cell-3" if seq % 2 else None,
    )


def pose(seq: int) -> RigidBodyPose:
    t_ns = 1_000_000_000 + seq * 8_333_333
    return RigidBodyPose(
        t_ns=t_ns,
        seq=seq,
        device_t_ns=t_ns - 2_000_000,
        frame_number=5_000 + seq,
        body_id=1,
        body_name="robot-tip",
        position_m=(0.125, 1.5, -0.75),
        orientation_xyzw=(0.0, 0.0, 0.0, 1.0),
        mean_error_m=0.0002,
        valid=True,
        latency_ns=3_000_000 if seq % 2 else None,
    )


def write_recording(path: Path) -> dict[str, int]:
    """A small recording over three channels; the number of messages per key."""
    counts = {GAZE_KEY: 0, STATE_KEY: 0, POSE_KEY: 0}
    # A tiny chunk size, so the file has many zstd chunks for the reader to index and decompress.
    with RecordingWriter(path, {"session": KEYS.session}, config_yaml="seed: 1\n", chunk_size=2048) as writer:
        for seq in range(40):
            writer.write(GAZE_KEY, gaze(seq, valid=seq % 4 != 0), log_time_ns=gaze(seq, True).t_ns + 1_000)
            counts[GAZE_KEY] += 1
            if seq % 2 == 0:
                state = game_state(seq // 2)
                writer.write(STATE_KEY, state, log_time_ns=state.t_ns + 2_000)
                counts[STATE_KEY] += 1
            p = pose(seq)
            writer.write(POSE_KEY, p, log_time_ns=p.t_ns + 3_000)
            counts[POSE_KEY] += 1
    return counts


def run_check(path: Path) -> tuple[int, dict[str, Any] | None, str]:
    assert NODE is not None
    result = subprocess.run(
        [NODE, str(CHECK_SCRIPT), str(path)], capture_output=True, text=True, timeout=60, cwd=REPO
    )
    lines = result.stdout.strip().splitlines()
    summary = json.loads(lines[-1]) if lines else None
    return result.returncode, summary, result.stderr


def test_recording_opens_and_validates_in_foxglove_reader(tmp_path: Path) -> None:
    path = tmp_path / "session.mcap"
    counts = write_recording(path)

    code, summary, stderr = run_check(path)

    assert code == 0, stderr
    assert summary is not None
    assert summary["channels"] == len(counts)
    assert summary["messages"] == sum(counts.values())
    assert summary["statistics_message_count"] == sum(counts.values())
    assert summary["invalid"] == 0
    assert summary["schemas"] == ["blockcopy.GameState", "blockcopy.GazeRay", "blockcopy.RigidBodyPose"]
    assert summary["chunk_compression"] == ["zstd"]
    assert summary["metadata"] == 2  # blockcopy.session and blockcopy.summary
    assert summary["attachments"] == 1  # config.yaml


def test_message_that_violates_its_schema_fails(tmp_path: Path) -> None:
    path = tmp_path / "bad.mcap"
    with RecordingWriter(path, {"session": KEYS.session}) as writer:
        for seq in range(3):
            writer.write(GAZE_KEY, gaze(seq, valid=True), log_time_ns=1_000 + seq)
        # Valid JSON, wrong for GazeRay's schema: a two-element origin, a string where a bool belongs.
        bad = {
            "t_ns": 5_000,
            "seq": 3,
            "device_t_ns": 4_000,
            "origin_mm": [1.0, 2.0],
            "direction": None,
            "valid": "yes",
        }
        writer.write_raw(GAZE_KEY, "GazeRay", json.dumps(bad).encode(), 5_000, gaze(3, valid=True))
        writer.write(GAZE_KEY, gaze(4, valid=False), log_time_ns=6_000)

    code, summary, stderr = run_check(path)

    assert code == 1, stderr
    assert summary is not None
    assert summary["messages"] == 5
    assert summary["invalid"] == 1
    assert f"{GAZE_KEY} sequence 3" in stderr
    assert "origin_mm" in stderr


def test_truncated_recording_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "session.mcap"
    write_recording(path)
    data = path.read_bytes()
    truncated = tmp_path / "truncated.mcap"
    truncated.write_bytes(data[: len(data) * 2 // 3])  # as a crash leaves it: no summary, no footer

    code, summary, stderr = run_check(truncated)

    assert code == 2, stderr
    assert summary is None
    assert "not a readable indexed MCAP file" in stderr


def write_scene_recording(path: Path, corrupt: bool = False) -> int:
    """The recording above with the scene channels a session writes; the scene messages' count.
    ``corrupt``: one SceneUpdate loses an entity's required ``frame_id``, written by hand."""
    from runtime.config import load_config_text
    from runtime.scene import SceneBuilder, encode_scene

    scene = SceneBuilder.for_config(load_config_text("{}", "<scene>"))
    with RecordingWriter(path, {"session": KEYS.session}, scene=scene) as writer:
        for seq in range(40):
            writer.write(POSE_KEY, pose(seq), log_time_ns=pose(seq).t_ns)
            state = game_state(seq)
            writer.write(STATE_KEY, state, log_time_ns=state.t_ns)
        if corrupt:
            bad = scene.update(game_state(41))
            del bad["entities"][0]["frame_id"]
            channel = writer._channels["/scene/update"]
            writer._writer.add_message(channel, 2_000_000_000, encode_scene(bad), 2_000_000_000, 999)
    return sum(s.messages for k, s in writer.stats.items() if k in ("/scene/update", "/scene/transforms"))


def test_scene_channels_validate_against_foxglove_own_schemas(tmp_path: Path) -> None:
    path = tmp_path / "scene.mcap"
    scene_messages = write_scene_recording(path)
    code, summary, stderr = run_check(path)
    assert code == 0, stderr
    assert summary is not None and summary["invalid"] == 0
    assert {"foxglove.SceneUpdate", "foxglove.FrameTransforms", "blockcopy.scene.Intent"} <= set(
        summary["schemas"]
    )
    # 40 states over 0.65 s at 10 Hz: one update and one set of transforms per 100 ms
    assert summary["foxglove"]["foxglove.SceneUpdate"] == summary["foxglove"]["foxglove.FrameTransforms"]
    assert sum(summary["foxglove"].values()) == scene_messages >= 12


def test_a_scene_message_foxglove_cannot_draw_fails(tmp_path: Path) -> None:
    path = tmp_path / "bad-scene.mcap"
    write_scene_recording(path, corrupt=True)
    code, summary, stderr = run_check(path)
    assert code == 1 and summary is not None and summary["invalid"] >= 1
    assert "not a valid foxglove.SceneUpdate" in stderr and "frame_id" in stderr
