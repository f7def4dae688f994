"""Screen, robot and gaze geometry: the one place that maps between frames.

Frames:
- motion capture (``_m``): Motive's, right-handed, Y up, metres.
- robot body: the rigid body that OptiTrack tracks; the tip and the eye tracker are fixed in it.
- tracker: the eye tracker's own frame, millimetres, fixed in the robot body by a mount transform.
- screen (``_mm``): the active area's top-left corner is the origin, x right, y down, z towards the
  viewer (right-handed: x × y = z), millimetres.

Quaternions are scalar-last ``(x, y, z, w)`` as Motive sends them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


class GeometryError(ValueError):
    """A transform that cannot be built from the given values."""


def quat_to_matrix(q: tuple[float, float, float, float] | Array) -> Array:
    """Rotation matrix of a unit quaternion (x, y, z, w); the quaternion is normalised first."""
    x, y, z, w = np.asarray(q, dtype=np.float64)
    n = x * x + y * y + z * z + w * w
    if not np.isfinite(n) or n < 1e-12:
        raise GeometryError(f"quaternion {tuple(q)} has no direction")
    s = 2.0 / n
    return np.array(
        [
            [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
            [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
            [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
        ]
    )


def matrix_to_quat(m: Array) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) with w >= 0 of a rotation matrix."""
    m = np.asarray(m, dtype=np.float64)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = (0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s)
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s)
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s)
    arr = np.array(q)
    arr /= np.linalg.norm(arr)
    if arr[3] < 0:
        arr = -arr
    return (float(arr[0]), float(arr[1]), float(arr[2]), float(arr[3]))


@dataclass(frozen=True)
class Pose:
    """A rigid transform: ``world = rotation @ local + translation`` (translation in metres)."""

    rotation: Array
    translation: Array

    @classmethod
    def from_quat(cls, position: tuple[float, ...] | Array, q: tuple[float, ...] | Array) -> Pose:
        return cls(quat_to_matrix(np.asarray(q)), np.asarray(position, dtype=np.float64))

    def apply(self, local: Array) -> Array:
        return self.rotation @ np.asarray(local, dtype=np.float64) + self.translation

    def rotate(self, local_dir: Array | tuple[float, ...]) -> Array:
        return self.rotation @ np.asarray(local_dir, dtype=np.float64)

    def inverse(self) -> Pose:
        rt = self.rotation.T
        return Pose(rt, -rt @ self.translation)

    def compose(self, inner: Pose) -> Pose:
        """The pose of a frame given ``inner`` relative to this one."""
        return Pose(self.rotation @ inner.rotation, self.apply(inner.translation))


@dataclass(frozen=True)
class Screen:
    """The screen's active area and its pose in the motion-capture frame.

    ``origin_m`` is the top-left corner; ``x_axis`` points right and ``y_axis`` down along the
    screen; both are in the motion-capture frame and are orthonormalised here.
    """

    width_mm: float
    height_mm: float
    origin_m: Array
    x_axis: Array
    y_axis: Array

    @classmethod
    def build(
        cls,
        width_mm: float,
        height_mm: float,
        origin_m: tuple[float, float, float],
        x_axis: tuple[float, float, float],
        y_axis: tuple[float, float, float],
    ) -> Screen:
        x = np.asarray(x_axis, dtype=np.float64)
        y = np.asarray(y_axis, dtype=np.float64)
        if np.linalg.norm(x) < 1e-9 or np.linalg.norm(y) < 1e-9:
            raise GeometryError(f"screen axes {x_axis}, {y_axis} must be non-zero")
        x = x / np.linalg.norm(x)
        y = y - (y @ x) * x
        if np.linalg.norm(y) < 1e-6:
            raise GeometryError(f"screen axes {x_axis} and {y_axis} are parallel")
        y = y / np.linalg.norm(y)
        return cls(width_mm, height_mm, np.asarray(origin_m, dtype=np.float64), x, y)

    @property
    def normal(self) -> Array:
        """Unit normal towards the viewer (x × y)."""
        return cross3(self.x_axis, self.y_axis)

    def to_screen_mm(self, world_m: Array) -> Array:
        """A motion-capture point in screen mm (x, y along the screen, z in front of it)."""
        d = np.asarray(world_m, dtype=np.float64) - self.origin_m
        return 1000.0 * np.array([d @ self.x_axis, d @ self.y_axis, d @ self.normal])

    def to_world_m(self, screen_mm: Array) -> Array:
        s = np.asarray(screen_mm, dtype=np.float64) / 1000.0
        z = s[2] if s.shape[0] > 2 else 0.0
        return self.origin_m + s[0] * self.x_axis + s[1] * self.y_axis + z * self.normal

    def contains(self, x_mm: float, y_mm: float) -> bool:
        return 0.0 <= x_mm <= self.width_mm and 0.0 <= y_mm <= self.height_mm

    def intersect(self, origin_m: Array, direction: Array) -> tuple[Array, float] | None:
        """Where a ray meets the screen plane: (point in screen mm with z = 0, distance in mm).

        ``None`` when the ray is parallel to the plane or the plane lies behind its origin.
        """
        d = np.asarray(direction, dtype=np.float64)
        norm = np.linalg.norm(d)
        if not np.isfinite(norm) or norm < 1e-12:
            return None
        d = d / norm
        denom = d @ self.normal
        if abs(denom) < 1e-9:
            return None
        t = ((self.origin_m - np.asarray(origin_m, dtype=np.float64)) @ self.normal) / denom
        if t <= 0:
            return None
        hit = self.to_screen_mm(np.asarray(origin_m) + t * d)
        hit[2] = 0.0
        return hit, float(1000.0 * t)


@dataclass(frozen=True)
class RobotGeometry:
    """Where the tip and the eye tracker sit on the robot body.

    ``tip_m``: the tip in the body frame. ``tracker``: the tracker frame in the body frame (its
    translation in metres); tracker-frame rays are in millimetres.
    """

    tip_m: Array
    tracker: Pose

    def tip_in_world(self, body: Pose) -> Array:
        return body.apply(self.tip_m)

    def ray_to_world(
        self, body: Pose, origin_mm: Array | tuple[float, ...], direction: Array | tuple[float, ...]
    ) -> tuple[Array, Array]:
        """A tracker-frame gaze ray (origin in mm) in the motion-capture frame (origin in m)."""
        tracker_in_world = body.compose(self.tracker)
        origin_m = tracker_in_world.apply(np.asarray(origin_mm, dtype=np.float64) / 1000.0)
        return origin_m, tracker_in_world.rotate(direction)

    def ray_to_tracker(self, body: Pose, origin_m: Array, direction: Array) -> tuple[Array, Array]:
        """A motion-capture ray in the tracker frame (origin in mm): the inverse of ray_to_world."""
        world_to_tracker = body.compose(self.tracker).inverse()
        origin_mm: Array = 1000.0 * world_to_tracker.apply(origin_m)
        return origin_mm, world_to_tracker.rotate(direction)


def gaze_on_screen(
    screen: Screen,
    robot: RobotGeometry,
    body: Pose,
    origin_mm: Array | tuple[float, float, float],
    direction: Array | tuple[float, float, float],
) -> tuple[Array, float] | None:
    """The gaze point in screen mm and the eye-to-screen distance in mm, or ``None``."""
    origin_m, dir_world = robot.ray_to_world(body, origin_mm, direction)
    return screen.intersect(origin_m, dir_world)


def cross3(a: Array, b: Array) -> Array:
    """``np.cross`` of two 3-vectors, the same arithmetic without its axis handling: a sample
    path calls it several times per pose (np.cross costs ~10 µs a call, this ~1 µs)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def tip_on_screen(screen: Screen, robot: RobotGeometry, body: Pose) -> Array:
    """The tip in screen mm (z = distance in front of the screen)."""
    return screen.to_screen_mm(robot.tip_in_world(body))


def look_rotation(forward: Array, up_hint: Array) -> Array:
    """A rotation whose -Z axis is ``forward`` and whose +Y axis is as close to ``up_hint`` as it
    can be (the robot's body frame: it points along its -Z, as OptiTrack tools often do)."""
    f = np.asarray(forward, dtype=np.float64)
    f = f / np.linalg.norm(f)
    z = -f
    x = cross3(np.asarray(up_hint, dtype=np.float64), z)
    if np.linalg.norm(x) < 1e-9:
        raise GeometryError(f"forward {tuple(forward)} is parallel to up {tuple(up_hint)}")
    x /= np.linalg.norm(x)
    y = cross3(z, x)
    return np.column_stack([x, y, z])


def body_pose_for_tip(screen: Screen, robot: RobotGeometry, tip_mm: Array, rotation: Array) -> Pose:
    """The robot body pose whose tip is at ``tip_mm`` (screen mm) with the given body rotation."""
    tip_world = screen.to_world_m(np.asarray(tip_mm, dtype=np.float64))
    return Pose(rotation, tip_world - rotation @ robot.tip_m)
