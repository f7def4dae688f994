"""Tip and screen calibration on synthetic data with known answers, with and without noise, and the
two commands end to end on real MCAP recordings written with RecordingWriter."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from devices.calibration import (
    CalibrationError,
    calibrate_screen_main,
    calibrate_tip_main,
    corner_points,
    pivot_calibration,
    rotation_matrices,
    screen_from_corners,
    still_periods,
)
from runtime.config import SessionConfig, load_config_text
from runtime.geometry import matrix_to_quat, quat_to_matrix
from runtime.messages import RigidBodyPose
from runtime.recording import RecordingWriter

TIP_M = np.array([0.012, -0.004, -0.181])
PIVOT_M = np.array([0.3, 1.1, -0.5])
RATE_HZ = 120


def axis_angle_quat(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    return np.array([*(axis * np.sin(angle_rad / 2)), np.cos(angle_rad / 2)])


def swung_poses(n: int, noise_m: float, seed: int = 0, spread_deg: float = 35.0) -> tuple[np.ndarray, ...]:
    """Poses of a body whose tip ``TIP_M`` stays at ``PIVOT_M`` while it swings about it."""
    rng = np.random.default_rng(seed)
    base = quat_to_matrix((0.0, 1.0, 0.0, 0.0))
    quats, positions = [], []
    for _ in range(n):
        axis = rng.normal(size=3)
        angle = np.radians(rng.uniform(-spread_deg, spread_deg))
        r = quat_to_matrix(tuple(axis_angle_quat(axis, angle))) @ base
        quats.append(matrix_to_quat(r))
        positions.append(PIVOT_M - r @ TIP_M + rng.normal(0.0, noise_m, size=3))
    return np.array(positions), np.array(quats)


def test_rotation_matrices_match_the_geometry_module() -> None:
    _, quats = swung_poses(20, 0.0)
    expected = np.stack([quat_to_matrix(tuple(q)) for q in quats])
    assert np.allclose(rotation_matrices(quats), expected, atol=1e-12)
    assert np.allclose(rotation_matrices([[0, 0, 0, 2.0]]), np.eye(3))  # normalised first


def test_pivot_exact() -> None:
    positions, quats = swung_poses(50, 0.0)
    tip, pivot, rms_mm = pivot_calibration(positions, quats)
    assert np.allclose(tip, TIP_M, atol=1e-9) and np.allclose(pivot, PIVOT_M, atol=1e-9)
    assert rms_mm < 1e-6


def test_pivot_with_noise() -> None:
    noise_m = 0.0003
    positions, quats = swung_poses(600, noise_m, seed=4)
    tip, pivot, rms_mm = pivot_calibration(positions, quats)
    assert np.linalg.norm(tip - TIP_M) < 0.0005 and np.linalg.norm(pivot - PIVOT_M) < 0.0005
    assert rms_mm == pytest.approx(noise_m * 1000 * np.sqrt(3), rel=0.15)  # the noise, seen in 3 axes


@pytest.mark.parametrize("case", ["hinge", "still", "too-few"])
def test_pivot_refuses_poses_that_do_not_fix_the_tip(case: str) -> None:
    if case == "hinge":  # swinging about one axis leaves the tip free along it
        quats = np.array([axis_angle_quat(np.array([0.0, 0.0, 1.0]), a) for a in np.linspace(-0.6, 0.6, 40)])
        positions = np.array([PIVOT_M - quat_to_matrix(tuple(q)) @ TIP_M for q in quats])
    elif case == "still":
        positions, quats = swung_poses(100, 0.0001, spread_deg=0.5)
    else:
        positions, quats = swung_poses(2, 0.0)
    with pytest.raises(CalibrationError, match="poses"):
        pivot_calibration(positions, quats)


def screen_corners(width_m: float, height_m: float, tilt_deg: float = 0.0) -> dict[str, np.ndarray]:
    """A screen facing -z (the default config's frame: x right, y down = -Y), tilted about x."""
    x = np.array([1.0, 0.0, 0.0])
    t = np.radians(tilt_deg)
    y = np.array([0.0, -np.cos(t), np.sin(t)])
    origin = np.array([-0.4428, 1.4, 0.02])
    return {
        "top_left": origin,
        "top_right": origin + width_m * x,
        "bottom_left": origin + height_m * y,
        "bottom_right": origin + width_m * x + height_m * y,
    }


@pytest.mark.parametrize("corners", [3, 4])
def test_screen_exact(corners: int) -> None:
    points = screen_corners(0.8856, 0.4981, tilt_deg=12.0)
    if corners == 3:
        del points["bottom_right"]
    origin, x, y, width_mm, height_mm, rms_mm = screen_from_corners(points)
    assert np.allclose(origin, points["top_left"]) and np.allclose(x, [1, 0, 0])
    assert np.allclose(y, [0, -np.cos(np.radians(12)), np.sin(np.radians(12))])
    assert (width_mm, height_mm) == (pytest.approx(885.6), pytest.approx(498.1))
    assert rms_mm < 1e-9


def test_screen_with_noise_and_a_skewed_corner() -> None:
    rng = np.random.default_rng(2)
    points = {k: v + rng.normal(0, 0.0005, 3) for k, v in screen_corners(0.8856, 0.4981).items()}
    origin, x, y, width_mm, height_mm, rms_mm = screen_from_corners(points)
    assert abs(width_mm - 885.6) < 1.5 and abs(height_mm - 498.1) < 1.5
    assert np.linalg.norm(origin - screen_corners(0.8856, 0.4981)["top_left"]) < 0.0015
    assert abs(x @ y) < 1e-12 and np.isclose(np.linalg.norm(x), 1) and np.isclose(np.linalg.norm(y), 1)
    assert 0.1 < rms_mm < 1.5

    skewed = dict(points, bottom_right=points["bottom_right"] + np.array([0.01, 0.0, 0.0]))
    assert screen_from_corners(skewed).rms_mm > 3  # a 10 mm error shows in the RMS


def test_screen_refuses_bad_corners() -> None:
    points = screen_corners(0.8, 0.5)
    with pytest.raises(CalibrationError, match="missing"):
        screen_from_corners({"top_left": points["top_left"], "top_right": points["top_right"]})
    bowtie = dict(points, top_right=points["bottom_right"], bottom_right=points["top_right"])
    with pytest.raises(CalibrationError, match="degenerate"):
        screen_from_corners(bowtie)


def corner_take(noise_m: float = 0.0002) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Tip positions at 120 Hz: a short pause, then each corner held 1.5 s with 0.7 s moves."""
    rng = np.random.default_rng(5)
    corners = screen_corners(0.8856, 0.4981)
    stops = [
        (np.array([0.0, 0.9, -0.3]), 0.6),  # a pause shorter than every corner: not chosen
        *((corners[c], 1.5) for c in ("top_left", "top_right", "bottom_right", "bottom_left")),
    ]
    points: list[np.ndarray] = []
    for (here, hold_s), nxt in zip(stops, [*stops[1:], (stops[-1][0] + [0, 0.3, 0], 0)], strict=True):
        points += [here] * int(hold_s * RATE_HZ)
        points += [here + (nxt[0] - here) * s for s in np.linspace(0, 1, int(0.7 * RATE_HZ))[1:-1]]
    tips = np.array(points) + rng.normal(0, noise_m, (len(points), 3))
    t_ns = np.arange(len(tips), dtype=np.int64) * (1_000_000_000 // RATE_HZ)
    return t_ns, tips, corners


def test_still_periods_find_the_corners_in_order() -> None:
    t_ns, tips, corners = corner_take()
    periods = still_periods(t_ns, tips)
    assert [round(p.duration_s, 1) for p in periods] == [0.6, 1.5, 1.5, 1.5, 1.5]
    found = corner_points(periods, 4)
    assert list(found) == ["top_left", "top_right", "bottom_right", "bottom_left"]
    assert all(np.linalg.norm(found[c] - corners[c]) < 0.0005 for c in found)
    three = corner_points(periods, 3)
    assert list(three) == ["top_left", "top_right", "bottom_left"]  # the first three of the take
    with pytest.raises(CalibrationError, match="still periods"):
        corner_points(periods[:3], 4)


def write_poses(path: Path, positions: np.ndarray, quats: np.ndarray, config: SessionConfig) -> None:
    meta = {"session": "cal", "config": config.to_json()}
    with RecordingWriter(path, meta) as writer:
        for i, (p, q) in enumerate(zip(positions, quats, strict=True)):
            t = i * 1_000_000_000 // RATE_HZ
            pose = RigidBodyPose(
                t_ns=t,
                seq=i,
                device_t_ns=t,
                frame_number=i,
                body_id=1,
                body_name="robot",
                position_m=(float(p[0]), float(p[1]), float(p[2])),
                orientation_xyzw=(float(q[0]), float(q[1]), float(q[2]), float(q[3])),
                mean_error_m=0.0002,
                valid=i % 50 != 7,
            )  # some untracked frames: skipped
            writer.write("bc/cal/optitrack/pose", pose, t)


def test_calibrate_tip_main_on_a_recording(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    positions, quats = swung_poses(1200, 0.0002, seed=9)
    positions[7] += 0.5  # an untracked frame's stale pose: must be ignored
    write_poses(tmp_path / "pivot.mcap", positions, quats, SessionConfig())
    out = tmp_path / "tip.yaml"
    assert calibrate_tip_main(tmp_path / "pivot.mcap", out) == 0
    fragment = yaml.safe_load(out.read_text())
    assert np.linalg.norm(np.array(fragment["robot"]["tip_m"]) - TIP_M) < 0.0003
    config = load_config_text(out.read_text(), str(out))
    assert config.robot.tip_m == tuple(fragment["robot"]["tip_m"])
    printed = capsys.readouterr().out
    assert "RMS residual" in printed and " mm" in printed and str(out) in printed


def test_calibrate_screen_main_on_a_recording(tmp_path: Path) -> None:
    _, tips, corners = corner_take()
    rng = np.random.default_rng(1)
    quats = np.array([axis_angle_quat(rng.normal(size=3), 0.3) for _ in tips])
    positions = tips - np.einsum("nij,j->ni", rotation_matrices(quats), TIP_M)
    config = load_config_text(f"robot: {{tip_m: {TIP_M.tolist()}}}", "test")
    write_poses(tmp_path / "corners.mcap", positions, quats, config)
    out = tmp_path / "screen.yaml"
    assert calibrate_screen_main(tmp_path / "corners.mcap", out) == 0  # the tip from the recording
    screen = load_config_text(out.read_text(), str(out)).screen
    assert abs(screen.width_mm - 885.6) < 1 and abs(screen.height_mm - 498.1) < 1
    assert np.linalg.norm(np.array(screen.pose.origin_m) - corners["top_left"]) < 0.001
    assert np.allclose(screen.pose.x_axis, [1, 0, 0], atol=2e-3)
    assert np.allclose(screen.pose.y_axis, [0, -1, 0], atol=2e-3)

    assert calibrate_screen_main(tmp_path / "corners.mcap", out, tip_m=(0.0, 0.0, 0.0)) == 1  # wrong tip


def test_commands_report_unusable_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap file")
    assert calibrate_tip_main(tmp_path / "junk.mcap", tmp_path / "tip.yaml") == 1
    assert "not a readable MCAP" in capsys.readouterr().err
    with RecordingWriter(tmp_path / "empty.mcap", {"session": "x"}):
        pass
    assert calibrate_screen_main(tmp_path / "empty.mcap", tmp_path / "s.yaml", tip_m=(0, 0, 0)) == 1
    assert "no valid optitrack/pose" in capsys.readouterr().err
    assert not (tmp_path / "tip.yaml").exists()
