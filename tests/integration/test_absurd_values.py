"""Well-typed messages with absurd values (seq beyond MCAP's uint32, times before the session or
years ahead of it, coordinates of 1e308, a zero quaternion) sent to the real recorder and fusion
processes: neither dies, neither records or fuses them as valid data, and both count them."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from pathlib import Path

import msgspec
import numpy as np
import pytest

from devices.fusion import Fusion
from runtime import keys
from runtime.config import load_config_text, robot_geometry, screen_geometry
from runtime.geometry import body_pose_for_tip, look_rotation, matrix_to_quat
from runtime.messages import GameEvent, GazeRay, Message, RigidBodyPose, ScreenGaze, encode
from runtime.recording import read_messages, read_metadata
from tests.support.roles import RoleProcess, role_process, wait_for

pytestmark = pytest.mark.slow

CONFIG = "session:\n  participant: T01\n"
FAR_NS = 10**15  # about eleven days
MAX_ABS_MM = 1e6


def gaze(t_ns: int, seq: int) -> ScreenGaze:
    return ScreenGaze(t_ns=t_ns, seq=seq, x_mm=100.0, y_mm=50.0, valid=True, on_screen=True, source_seq=seq)


def event(t_ns: int, seq: int) -> GameEvent:
    return GameEvent(t_ns=t_ns, seq=seq, trial=0, kind="rotate")


def test_recorder_survives_counts_and_never_records_absurd_values(tmp_path: Path) -> None:
    with role_process("recorder", CONFIG, tmp_path) as rec:
        rec.control("prepare_trial")
        rec.wait_detail("recording 0")
        now = rec.clock.now_ns()
        absurd: list[tuple[tuple[str, str], Message]] = []
        for stream, make in ((keys.FUSION_GAZE, gaze), (keys.GAME_EVENTS, event)):
            absurd += [
                (stream, make(now, 2**32)),
                (stream, make(now, -1)),
                (stream, make(2**64, 1)),
                (stream, make(-5, 1)),
                (stream, make(now + FAR_NS, 1)),
            ]
        absurd.append((keys.FUSION_GAZE, msgspec.structs.replace(gaze(now, 1), x_mm=1e308)))
        absurd.append((keys.FUSION_GAZE, msgspec.structs.replace(gaze(now, 1), y_mm=None)))  # NaN on the wire
        for stream, make in ((keys.FUSION_GAZE, gaze), (keys.GAME_EVENTS, event)):
            rec.put(*stream, encode(make(rec.clock.now_ns(), 0)))
        for stream, msg in absurd:
            rec.put(*stream, encode(msg))
        rec.put(*keys.FUSION_GAZE, b'{"t_ns": "soon"}')
        for stream, make in ((keys.FUSION_GAZE, gaze), (keys.GAME_EVENTS, event)):
            rec.put(*stream, encode(make(rec.clock.now_ns(), 1)))
        time.sleep(0.5)
        rec.control("end_trial")
        rec.wait_detail("closed 0")
        counters = rec.counters
        assert rec.stop() == 0, rec.log_tail()
    (path,) = (tmp_path / "session").glob("*.mcap")
    recorded = list(read_messages(path))
    assert sorted((r.key.split("/", 2)[2], r.message.seq) for r in recorded) == [
        ("fusion/gaze", 0),
        ("fusion/gaze", 1),
        ("game/events", 0),
        ("game/events", 1),
    ]
    assert read_metadata(path)["blockcopy.summary"]["total_gaps"] == "0"
    assert counters.get("rejected_out_of_range", 0) == len(absurd) - 2, counters
    assert counters.get("rejected_future", 0) == 2, counters
    assert counters.get("rejected_malformed", 0) == 1, counters


# --- fusion ------------------------------------------------------------------------------------

SCREEN = screen_geometry(load_config_text(CONFIG, "test"))
ROBOT = robot_geometry(load_config_text(CONFIG, "test"))
EYE_MM = np.array([442.8, 300.0, 650.0])


def pose(tip_mm: tuple[float, float, float], t_ns: int, seq: int) -> RigidBodyPose:
    """The robot, pointing at the screen, with its tip at ``tip_mm`` (screen mm)."""
    body = body_pose_for_tip(SCREEN, ROBOT, np.array(tip_mm), look_rotation(-SCREEN.normal, -SCREEN.y_axis))
    return RigidBodyPose(
        t_ns=t_ns,
        seq=seq,
        device_t_ns=t_ns,
        frame_number=seq,
        body_id=1,
        body_name="robot",
        position_m=tuple(float(v) for v in body.translation),  # type: ignore[arg-type]
        orientation_xyzw=matrix_to_quat(body.rotation),
        mean_error_m=0.001,
        valid=True,
    )


def ray(t_ns: int, seq: int) -> GazeRay:
    """A gaze ray, in the tracker's frame, at the screen's centre as seen with the robot at A."""
    body = body_pose_for_tip(SCREEN, ROBOT, np.array(TIP_A), look_rotation(-SCREEN.normal, -SCREEN.y_axis))
    eye_m = SCREEN.to_world_m(EYE_MM)
    target_m = SCREEN.to_world_m(np.array([442.8, 249.0, 0.0]))
    origin, direction = ROBOT.ray_to_tracker(
        body, eye_m, (target_m - eye_m) / np.linalg.norm(target_m - eye_m)
    )
    return GazeRay(
        t_ns=t_ns,
        seq=seq,
        device_t_ns=t_ns,
        origin_mm=tuple(float(v) for v in origin),  # type: ignore[arg-type]
        direction=tuple(float(v) for v in direction),  # type: ignore[arg-type]
        valid=True,
    )


TIP_A, TIP_B = (300.0, 200.0, 250.0), (420.0, 260.0, 300.0)
POSE_KEY, RAY_KEY = keys.OPTITRACK_POSE, keys.EYETRACKER_GAZE

Absurd = Callable[[int], tuple[tuple[str, str], Message]]
CASES: dict[str, Absurd] = {
    "pose with a zero quaternion": lambda now: (
        POSE_KEY,
        msgspec.structs.replace(pose(TIP_B, now, 1), orientation_xyzw=(0.0, 0.0, 0.0, 0.0)),
    ),
    "pose at 1e308 m": lambda now: (
        POSE_KEY,
        msgspec.structs.replace(pose(TIP_B, now, 1), position_m=(1e308, 0, 0)),
    ),
    "pose 1e15 ns ahead": lambda now: (POSE_KEY, pose(TIP_B, now + FAR_NS, 1)),
    "gaze ray 1e15 ns ahead": lambda now: (RAY_KEY, ray(now + FAR_NS, 0)),
    "gaze ray before the session": lambda now: (RAY_KEY, ray(-1, 0)),
    "gaze ray from 1e308 mm": lambda now: (
        RAY_KEY,
        msgspec.structs.replace(ray(now, 0), origin_mm=(1e308, 0, 0)),
    ),
    "gaze ray of no direction": lambda now: (
        RAY_KEY,
        msgspec.structs.replace(ray(now, 0), direction=(0, 0, 0)),
    ),
}


class Outputs:
    """Fusion's output as it is on the wire (raw JSON: bounds not applied)."""

    def __init__(self, rp: RoleProcess):
        self.raw: list[tuple[str, dict[str, object]]] = []
        self.lock = threading.Lock()
        prefix = rp.keys.data("fusion", "x").rsplit("/", 1)[0]
        rp.bus.subscribe_raw(prefix + "/*", self.on_sample)

    def on_sample(self, key: str, payload: bytes) -> None:
        with self.lock:
            self.raw.append((key.rsplit("/", 1)[1], json.loads(payload)))

    def gaze_for(self, ray_seq: int) -> list[dict[str, object]]:
        with self.lock:
            return [g for s, g in self.raw if s == "gaze" and g["source_seq"] == ray_seq]


@pytest.mark.parametrize("case", sorted(CASES))
def test_fusion_survives_counts_and_never_fuses_absurd_values(tmp_path: Path, case: str) -> None:
    with role_process("fusion", CONFIG, tmp_path) as fu:
        out = Outputs(fu)
        clock = fu.clock
        pose_a = pose(TIP_A, clock.now_ns(), 0)
        fu.put(*POSE_KEY, encode(pose_a))
        time.sleep(0.05)
        stream, absurd = CASES[case](clock.now_ns())
        fu.put(*stream, encode(absurd))
        time.sleep(0.05)
        pose_b = pose(TIP_B, clock.now_ns(), 2)
        fu.put(*POSE_KEY, encode(pose_b))
        time.sleep(0.05)
        good = ray(clock.now_ns(), 7)
        fu.put(*RAY_KEY, encode(good))
        wait_for(lambda: out.gaze_for(7) or fu.proc.poll() is not None, 10, "the fused gaze")
        time.sleep(0.7)  # a held sample is released after 0.5 s
        end_ns = clock.now_ns()
        assert fu.proc.poll() is None, fu.log_tail()
        assert fu.stop() == 0, fu.log_tail()
        time.sleep(0.1)
        counters = fu.counters  # its last status, sent as it stopped

    expected = Fusion(SCREEN, ROBOT)
    expected.on_pose(pose_a)
    expected.on_pose(pose_b)
    want = expected.on_gaze(good)
    (got,) = out.gaze_for(7)
    assert got["valid"] and want.valid and want.x_mm is not None and want.y_mm is not None
    assert (got["x_mm"], got["y_mm"]) == pytest.approx((want.x_mm, want.y_mm), abs=1e-6)  # fused with B
    for _, sample in out.raw:
        t_ns = sample["t_ns"]
        assert isinstance(t_ns, int) and 0 <= t_ns <= end_ns, sample
        for name in ("x_mm", "y_mm", "z_mm"):
            v = sample.get(name)
            assert v is None or abs(float(v)) <= MAX_ABS_MM, sample  # type: ignore[arg-type]
    rejected = {k: v for k, v in counters.items() if k.startswith("rejected")}
    assert sum(rejected.values()) == 1 and next(iter(rejected)).endswith("/".join(stream)), counters
