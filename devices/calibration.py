"""Calibration from OptiTrack recordings: the robot's tip and the screen's pose.

- **Tip (pivot calibration).** With the tip held in a small divot, the robot is swung about it:
  every pose ``(R_i, p_i)`` then maps the unknown tip ``t`` (body frame) to the same unknown
  ``pivot`` (mocap frame), ``R_i t + p_i = pivot``. Stacking ``[R_i, -I] [t; pivot] = -p_i`` gives
  a linear least-squares problem; the residuals' RMS says how good the take was.
- **Screen (corners).** With the calibrated tip, the tip touches the active area's corners in
  order, holding still on each. The still periods of the tip are found, the longest 3 or 4 are
  taken in time order as ``top_left, top_right, bottom_right, bottom_left`` (3: without
  ``bottom_right``), and a rectangle is fitted to them.

``calibrate_tip_main`` and ``calibrate_screen_main`` read a recording and write a YAML fragment
that a session config can include (``robot: {tip_m: …}``, ``screen: {…}``).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray

from runtime.keys import OPTITRACK_POSE
from runtime.recording import RecordingError, TrialRecording, read_session_metadata

Array = NDArray[np.float64]

#: Smallest singular-value ratio of the pivot system: below it the poses swing about one axis only
#: (or hardly at all), which leaves the tip undetermined along that axis.
MIN_PIVOT_CONDITION = 0.02
#: A still period: the tip stays within this radius of where the period began, for this long.
STILL_RADIUS_M = 0.003
MIN_STILL_S = 0.5
#: Still periods closer than this are the same place (a pause split by a twitch).
SAME_PLACE_M = 0.010
CORNER_ORDER = ("top_left", "top_right", "bottom_right", "bottom_left")
#: Corners farther than this (RMS) from a rectangle are not a screen: wrong order, or a wrong tip.
MAX_SCREEN_RMS_MM = 10.0


class CalibrationError(Exception):
    """Data that cannot give a calibration; the message says what is missing."""


class PivotCalibration(NamedTuple):
    """The tip in the body frame (m), the pivot in the mocap frame (m), the residuals' RMS (mm)."""

    tip_offset_body_m: Array
    pivot_point_world_m: Array
    rms_residual_mm: float


class ScreenCalibration(NamedTuple):
    """The fitted active area: top-left corner, unit axes (right, down), size, corner RMS (mm)."""

    origin_m: Array
    x_axis: Array
    y_axis: Array
    width_mm: float
    height_mm: float
    rms_mm: float


def rotation_matrices(quats_xyzw: ArrayLike) -> Array:
    """``(N, 3, 3)`` rotations of ``(N, 4)`` quaternions (x, y, z, w), each normalised first."""
    q = np.asarray(quats_xyzw, dtype=np.float64).reshape(-1, 4)
    norms = np.linalg.norm(q, axis=1)
    if not np.all(np.isfinite(norms)) or np.any(norms < 1e-9):
        raise CalibrationError("a quaternion is zero or not finite")
    x, y, z, w = (q / norms[:, None]).T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1),
        ],
        axis=1,
    )


def pivot_calibration(positions_m: ArrayLike, quats_xyzw: ArrayLike) -> PivotCalibration:
    """Least-squares tip offset and pivot point of poses swung about a fixed tip."""
    p = np.asarray(positions_m, dtype=np.float64).reshape(-1, 3)
    rotations = rotation_matrices(quats_xyzw)
    n = len(p)
    if n != len(rotations):
        raise CalibrationError(f"{n} positions but {len(rotations)} orientations")
    if n < 3 or not np.all(np.isfinite(p)):
        raise CalibrationError(f"pivot calibration needs at least 3 finite poses, got {n}")
    a = np.concatenate([rotations.reshape(3 * n, 3), -np.tile(np.eye(3), (n, 1))], axis=1)
    solution, _, _, singular = np.linalg.lstsq(a, -p.reshape(3 * n), rcond=None)
    condition = singular[-1] / singular[0]
    if condition < MIN_PIVOT_CONDITION:
        raise CalibrationError(
            f"the poses do not fix the tip (condition {condition:.4f} < {MIN_PIVOT_CONDITION}): swing the "
            "robot further about its tip, in two directions"
        )
    tip, pivot = solution[:3], solution[3:]
    residuals = rotations @ tip + p - pivot
    rms_mm = float(np.sqrt(np.mean(np.sum(residuals**2, axis=1)))) * 1000
    return PivotCalibration(tip, pivot, rms_mm)


def _unit(v: Array, what: str) -> Array:
    norm = float(np.linalg.norm(v))
    if norm < 1e-6:
        raise CalibrationError(f"{what} is degenerate: the corners coincide")
    return v / norm


def screen_from_corners(points_m: Mapping[str, ArrayLike]) -> ScreenCalibration:
    """The rectangle through ``top_left``, ``top_right``, ``bottom_left`` and, if given,
    ``bottom_right`` (mocap frame, m).

    With 3 corners the x axis runs along the top edge and the y axis is the left edge made
    orthogonal to it. With 4 the corners are projected onto their best-fit plane and the axes are
    the mean edge directions, orthogonalised symmetrically; the size is the least-squares fit with
    those axes. ``rms_mm`` is the RMS distance from each measured corner to the fitted one.
    """
    missing = [c for c in ("top_left", "top_right", "bottom_left") if c not in points_m]
    unknown = sorted(set(points_m) - set(CORNER_ORDER))
    if missing or unknown:
        raise CalibrationError(
            f"corners: missing {missing}, unknown {unknown} (expected {list(CORNER_ORDER)})"
        )
    names = [c for c in CORNER_ORDER if c in points_m]
    pts = {c: np.asarray(points_m[c], dtype=np.float64).reshape(3) for c in names}
    tl, tr, bl = pts["top_left"], pts["top_right"], pts["bottom_left"]
    if "bottom_right" not in pts:
        x = _unit(tr - tl, "the top edge")
        y = _unit((bl - tl) - ((bl - tl) @ x) * x, "the left edge")
        origin, width, height = tl, float((tr - tl) @ x), float((bl - tl) @ y)
    else:
        br = pts["bottom_right"]
        stacked = np.stack([pts[c] for c in names])
        centre = stacked.mean(axis=0)
        normal = np.linalg.svd(stacked - centre)[2][2]
        along = (tr - tl) + (br - bl)
        down = (bl - tl) + (br - tr)
        x0 = _unit(along - (along @ normal) * normal, "the top and bottom edges")
        y0 = _unit(down - (down @ normal) * normal, "the left and right edges")
        b1, b2 = _unit(x0 + y0, "the screen"), _unit(x0 - y0, "the screen")
        x, y = _unit(b1 + b2, "the x axis"), _unit(b1 - b2, "the y axis")
        u = {c: float((pts[c] - centre) @ x) for c in names}
        v = {c: float((pts[c] - centre) @ y) for c in names}
        width = (u["top_right"] + u["bottom_right"] - u["top_left"] - u["bottom_left"]) / 2
        height = (v["bottom_left"] + v["bottom_right"] - v["top_left"] - v["top_right"]) / 2
        origin = centre - width / 2 * x - height / 2 * y
    if width <= 0 or height <= 0:
        raise CalibrationError(
            f"corners out of order: width {width * 1000:.1f} mm, height {height * 1000:.1f} mm"
        )
    offsets = {"top_left": (0, 0), "top_right": (1, 0), "bottom_left": (0, 1), "bottom_right": (1, 1)}
    fitted = {c: origin + offsets[c][0] * width * x + offsets[c][1] * height * y for c in names}
    rms_mm = float(np.sqrt(np.mean([np.sum((pts[c] - fitted[c]) ** 2) for c in names]))) * 1000
    return ScreenCalibration(origin, x, y, width * 1000, height * 1000, rms_mm)


# --- recordings ------------------------------------------------------------------------------


@dataclass(frozen=True)
class PoseSamples:
    """The valid poses of a recording, as arrays."""

    t_ns: NDArray[np.int64]
    positions_m: Array
    quats_xyzw: Array

    def tip_positions_m(self, tip_body_m: ArrayLike) -> Array:
        """Where the tip ``tip_body_m`` (body frame) was in each pose (mocap frame)."""
        tip = np.asarray(tip_body_m, dtype=np.float64).reshape(3)
        return rotation_matrices(self.quats_xyzw) @ tip + self.positions_m


def load_poses(recording: Path | str) -> PoseSamples:
    """Every valid ``RigidBodyPose`` on a ``…/optitrack/pose`` channel, in time order."""
    poses = [p for p in TrialRecording.open(recording, (OPTITRACK_POSE,)).of(OPTITRACK_POSE) if p.valid]
    if not poses:
        raise CalibrationError(f"{recording}: no valid optitrack/pose samples")
    return PoseSamples(
        np.array([p.t_ns for p in poses], dtype=np.int64),
        np.array([p.position_m for p in poses], dtype=np.float64),
        np.array([p.orientation_xyzw for p in poses], dtype=np.float64),
    )


@dataclass(frozen=True)
class StillPeriod:
    """A stretch of samples where a point stayed within :data:`STILL_RADIUS_M` of its start."""

    start_ns: int
    end_ns: int
    mean_m: Array

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9


def still_periods(
    t_ns: NDArray[np.int64], points_m: Array, radius_m: float = STILL_RADIUS_M, min_s: float = MIN_STILL_S
) -> list[StillPeriod]:
    """The periods of at least ``min_s`` in which the point stays within ``radius_m`` of where the
    period began; neighbouring periods at the same place (within :data:`SAME_PLACE_M`) are merged."""
    periods: list[StillPeriod] = []
    start, n = 0, len(points_m)
    while start < n:
        end = _first_far(points_m, start, radius_m)
        if (t_ns[end - 1] - t_ns[start]) / 1e9 >= min_s:
            period = StillPeriod(int(t_ns[start]), int(t_ns[end - 1]), points_m[start:end].mean(axis=0))
            last = periods[-1] if periods else None
            if last is not None and np.linalg.norm(last.mean_m - period.mean_m) < SAME_PLACE_M:
                mean = (last.mean_m + period.mean_m) / 2
                periods[-1] = StillPeriod(last.start_ns, period.end_ns, mean)
            else:
                periods.append(period)
            start = end
        else:
            start += 1
    return periods


def _first_far(points_m: Array, start: int, radius_m: float) -> int:
    """The first index after ``start`` farther than ``radius_m`` from it (``len`` if none); looks
    at a growing window, so a moving point costs a few samples per start, not the whole array."""
    window = 16
    while True:
        chunk = points_m[start : start + window]
        far = np.nonzero(np.linalg.norm(chunk - points_m[start], axis=1) > radius_m)[0]
        if len(far):
            return start + int(far[0])
        if start + window >= len(points_m):
            return len(points_m)
        window *= 4


def corner_points(periods: Sequence[StillPeriod], corners: int = 4) -> dict[str, Array]:
    """The ``corners`` longest still periods, in time order, as ``top_left, top_right,
    bottom_right[, bottom_left]`` (3 corners: ``top_left, top_right, bottom_left``)."""
    if corners not in (3, 4):
        raise CalibrationError(f"corners must be 3 or 4, got {corners}")
    if len(periods) < corners:
        raise CalibrationError(
            f"found {len(periods)} still periods of at least {MIN_STILL_S} s, need {corners}: hold the tip "
            "still on each corner"
        )
    by_length = sorted(periods, key=lambda p: p.end_ns - p.start_ns)
    longest = sorted(by_length[-corners:], key=lambda p: p.start_ns)
    order = CORNER_ORDER if corners == 4 else ("top_left", "top_right", "bottom_left")
    return {name: period.mean_m for name, period in zip(order, longest, strict=True)}


def tip_from_recording(recording: Path | str) -> tuple[float, float, float]:
    """``robot.tip_m`` of the config the recording was made with."""
    config = read_session_metadata(recording, required=False).config
    try:
        tip = json.loads(config)["robot"]["tip_m"]
        return (float(tip[0]), float(tip[1]), float(tip[2]))
    except (KeyError, ValueError, TypeError, IndexError) as err:
        raise CalibrationError(f"{recording}: no robot.tip_m in its config; give the tip") from err


# --- commands --------------------------------------------------------------------------------


def _floats(values: ArrayLike, digits: int) -> list[float]:
    return [round(float(v), digits) for v in np.asarray(values).reshape(-1)]


def _write_fragment(out: Path, comment: str, fragment: dict[str, Any]) -> None:
    text = yaml.safe_dump(fragment, sort_keys=False, default_flow_style=None)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(f"# {comment}\n{text}")


def calibrate_tip_main(recording: Path, out: Path) -> int:
    """Pivot-calibrate the tip from a recording; write ``robot: {tip_m: …}`` to ``out``."""
    try:
        samples = load_poses(recording)
        result = pivot_calibration(samples.positions_m, samples.quats_xyzw)
    except (CalibrationError, RecordingError) as err:
        print(f"blockcopy calibrate tip: {err}", file=sys.stderr)
        return 1
    tip_mm = ", ".join(f"{v * 1000:.2f}" for v in result.tip_offset_body_m)
    comment = (
        f"blockcopy calibrate tip {recording}: {len(samples.t_ns)} poses, "
        f"RMS residual {result.rms_residual_mm:.2f} mm"
    )
    _write_fragment(out, comment, {"robot": {"tip_m": _floats(result.tip_offset_body_m, 6)}})
    print(f"tip offset (body frame): ({tip_mm}) mm")
    print(f"pivot (mocap frame): ({', '.join(f'{v:.4f}' for v in result.pivot_point_world_m)}) m")
    print(f"RMS residual: {result.rms_residual_mm:.2f} mm over {len(samples.t_ns)} poses")
    print(f"wrote {out}")
    return 0


def calibrate_screen_main(
    recording: Path, out: Path, tip_m: Sequence[float] | None = None, corners: int = 4
) -> int:
    """Fit the screen to the tip's still periods; write ``screen: {width_mm, height_mm, pose}``.

    ``tip_m``: the tip in the body frame; default: ``robot.tip_m`` of the recording's config.
    """
    try:
        samples = load_poses(recording)
        tip = tip_from_recording(recording) if tip_m is None else tuple(tip_m)
        tips = samples.tip_positions_m(tip)
        points = corner_points(still_periods(samples.t_ns, tips), corners)
        result = screen_from_corners(points)
        if result.rms_mm > MAX_SCREEN_RMS_MM:
            raise CalibrationError(
                f"the corners are {result.rms_mm:.1f} mm (RMS) from a rectangle, more than "
                f"{MAX_SCREEN_RMS_MM} mm: were they touched in the order {', '.join(points)}?"
            )
    except (CalibrationError, RecordingError) as err:
        print(f"blockcopy calibrate screen: {err}", file=sys.stderr)
        return 1
    fragment = {
        "screen": {
            "width_mm": round(result.width_mm, 1),
            "height_mm": round(result.height_mm, 1),
            "pose": {
                "origin_m": _floats(result.origin_m, 5),
                "x_axis": _floats(result.x_axis, 6),
                "y_axis": _floats(result.y_axis, 6),
            },
        }
    }
    comment = f"blockcopy calibrate screen {recording}: {corners} corners, RMS {result.rms_mm:.2f} mm"
    _write_fragment(out, comment, fragment)
    normal = np.cross(result.x_axis, result.y_axis)
    print(f"screen: {result.width_mm:.1f} x {result.height_mm:.1f} mm, corner RMS {result.rms_mm:.2f} mm")
    print(f"  normal towards the viewer (check it): ({', '.join(f'{v:.3f}' for v in normal)})")
    for name, point in points.items():
        print(f"  {name}: ({', '.join(f'{v:.4f}' for v in point)}) m")
    print(f"wrote {out}")
    return 0
