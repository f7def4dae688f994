"""Device models for simulation: the motion-capture rig and the robot-mounted eye tracker.

Both turn the simulated participant's true tip and gaze (any object with ``at(t_ns)``, e.g.
:class:`devices.participant.tracks.TipTrack`) into what the real devices would report, with
their imperfections, deterministically from a seed. They are shared by the live simulated
backends and by the batch simulator; they read no clock and do no I/O.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import astuple, dataclass, fields
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from runtime.geometry import (
    Array,
    Pose,
    RobotGeometry,
    Screen,
    body_pose_for_tip,
    cross3,
    look_rotation,
    matrix_to_quat,
)
from runtime.geometry_vectorised import (
    dot,
    look_rotation_many,
    matrix_to_quat_many,
    matvec,
    normalise,
    to_world_m_many,
)
from runtime.messages import GazeRay, RigidBodyPose

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Draw = Callable[[np.random.Generator], float]
IntArray = NDArray[np.int64]

# --- what the live simulated backends and the batch simulator share -------------------------------

#: How far each simulated device's own clock reads ahead of the session's (device timestamps differ
#: from session time, as real devices' do): the Motive clock started before the session, the
#: tracker's clock (µs since it booted, as Tobii's) and the handle's too.
MOCAP_DEVICE_OFFSET_NS = 1_000_000_000_000
EYETRACKER_DEVICE_OFFSET_NS = 500_000_000_000
HANDLE_DEVICE_OFFSET_NS = 250_000_000_000


def mocap_seed(participant_seed: int) -> int:
    """The seed of the motion-capture model (the OptiTrack's, and the eye tracker's own copy of
    the hand's pose) for a participant of ``participant_seed``."""
    return 1000 + participant_seed


def eyetracker_seed(participant_seed: int) -> int:
    """The seed of the eye-tracker model's faults for a participant of ``participant_seed``."""
    return 2000 + participant_seed


class PointTrack2(Protocol):
    """A 2-D point over time, e.g. :class:`devices.participant.tracks.GazeTrack`."""

    def at(self, t_ns: int) -> tuple[float, float]: ...


class PointTrack3(Protocol):
    """A 3-D point over time, e.g. :class:`devices.participant.tracks.TipTrack`."""

    def at(self, t_ns: int) -> tuple[float, float, float]: ...


class PointTrackMany(Protocol):
    """A point over time queried at many times at once (``(n, dims)``), e.g. the tracks' ``at_many``."""

    def at_many(self, t_ns: IntArray) -> Array: ...


@dataclass(frozen=True)
class TrackerFaults:
    """The eye tracker's imperfections (see ``docs/participant-model.md`` for the sources)."""

    offset_deg: float = 0.7
    noise_deg_rms: float = 0.3
    blink_per_min: float = 12.5
    blink_min_ms: float = 100.0
    blink_max_ms: float = 300.0
    loss_per_min: float = 40.0
    loss_median_ms: float = 85.0
    loss_min_ms: float = 60.0
    loss_max_ms: float = 500.0
    long_loss_every_min_s: float = 30.0
    long_loss_every_max_s: float = 60.0
    long_loss_median_s: float = 0.7
    #: Extra offset at the screen's edge, growing linearly from its centre (direction per trial).
    offset_gradient_deg: float = 0.0
    #: The offset's random-walk drift within a trial (SD after one minute).
    drift_deg_per_min: float = 0.0
    #: The robot-mounted tracker loses the eyes while the robot moves faster than this (0: never).
    reach_loss_speed_mm_s: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"TrackerFaults.{f.name}: {value!r}, expected a finite value >= 0")
        for lo, hi in (
            ("blink_min_ms", "blink_max_ms"),
            ("loss_min_ms", "loss_max_ms"),
            ("long_loss_every_min_s", "long_loss_every_max_s"),
        ):
            if getattr(self, lo) > getattr(self, hi):
                raise ValueError(f"TrackerFaults: {lo} {getattr(self, lo)} > {hi} {getattr(self, hi)}")

    @classmethod
    def none(cls) -> TrackerFaults:
        """A perfect tracker (for geometry tests)."""
        return cls(*(0.0 for _ in astuple(cls())))


class Outages:
    """A renewal process of outages: gap, outage, gap, ... generated lazily as time advances.

    Queries are expected to move forward; intervals more than 5 s behind the newest query are
    forgotten.
    """

    def __init__(self, rng: np.random.Generator, gap_s: Draw, length_s: Draw) -> None:
        self._rng = rng
        self._gap_s = gap_s
        self._length_s = length_s
        self._intervals: deque[tuple[int, int]] = deque()
        self._horizon_ns = 0

    def covers(self, t_ns: int) -> bool:
        """Whether ``t_ns`` lies inside an outage."""
        while self._horizon_ns <= t_ns:
            gap_s = self._gap_s(self._rng)
            if not math.isfinite(gap_s):
                self._horizon_ns = 1 << 62
                break
            start = self._horizon_ns + round(1e9 * gap_s)
            end = start + max(1, round(1e9 * self._length_s(self._rng)))
            self._intervals.append((start, end))
            self._horizon_ns = end
        while len(self._intervals) > 1 and self._intervals[0][1] < t_ns - 5_000_000_000:
            self._intervals.popleft()
        return any(s <= t_ns < e for s, e in self._intervals)

    def covers_many(self, t_ns: IntArray) -> NDArray[np.bool_]:
        """:meth:`covers` at each of ``t_ns`` (ascending, spanning less than 5 s): the same
        outages are drawn, in the same order, as by the scalar queries."""
        last = int(t_ns[-1]) if len(t_ns) else 0
        if len(t_ns):
            self.covers(int(t_ns[0]))
            self.covers(last)
        if not self._intervals:
            return np.zeros(len(t_ns), dtype=bool)
        starts = np.array([iv[0] for iv in self._intervals], dtype=np.int64)
        ends = np.array([iv[1] for iv in self._intervals], dtype=np.int64)
        i = np.searchsorted(starts, t_ns, side="right") - 1
        return np.asarray((i >= 0) & (t_ns < ends[np.maximum(i, 0)]))


def _poisson_gap(rate_per_min: float) -> Draw:
    if rate_per_min <= 0:
        return lambda rng: math.inf
    mean_s = 60.0 / rate_per_min
    return lambda rng: float(rng.exponential(mean_s))


def _uniform(lo: float, hi: float) -> Draw:
    if hi <= 0:
        return lambda rng: math.inf
    return lambda rng: float(rng.uniform(lo, hi))


def _lognormal(median: float, sigma: float, lo: float, hi: float) -> Draw:
    return lambda rng: min(hi, max(lo, median * math.exp(sigma * float(rng.standard_normal()))))


def _perpendicular_basis(d: Array, right: Array) -> tuple[Array, Array]:
    """Two unit vectors perpendicular to ``d``: one towards ``right``, one completing the frame."""
    u = right - (right @ d) * d
    u /= np.linalg.norm(u)
    return u, cross3(d, u)


def _deflect(d: Array, right: Array, yaw_deg: float, pitch_deg: float) -> Array:
    """``d`` turned by small angles about the two axes perpendicular to it."""
    u, v = _perpendicular_basis(d, right)
    out = d + math.tan(math.radians(yaw_deg)) * u + math.tan(math.radians(pitch_deg)) * v
    return np.asarray(out / np.linalg.norm(out))


@dataclass(frozen=True)
class _Wobble:
    """A slow, smooth wobble: a sum of two sinusoids per axis, in degrees."""

    amplitudes_deg: Array  # (2 axes, 2 components)
    freqs_hz: Array
    phases: Array

    @classmethod
    def draw(cls, rng: np.random.Generator, amplitude_deg: float) -> _Wobble:
        return cls(
            amplitude_deg * rng.uniform(0.5, 1.0, size=(2, 2)),
            rng.uniform(0.05, 0.4, size=(2, 2)),
            rng.uniform(0, 2 * math.pi, size=(2, 2)),
        )

    def at(self, t_ns: int) -> tuple[float, float]:
        t_s = t_ns / 1e9
        values = (self.amplitudes_deg * np.sin(2 * math.pi * self.freqs_hz * t_s + self.phases)).sum(axis=1)
        return float(values[0]), float(values[1])

    def at_many(self, t_ns: IntArray) -> Array:
        """:meth:`at` at each of ``t_ns``: shape ``(n, 2)``."""
        t_s = (np.asarray(t_ns) / 1e9)[:, None, None]
        phase = 2 * math.pi * self.freqs_hz * t_s + self.phases
        return np.asarray((self.amplitudes_deg * np.sin(phase)).sum(axis=2))


#: Makes :class:`_Drift`'s RMS change over one minute its ``deg_per_min`` (0.357 without it).
DRIFT_SCALE = 2.8


@dataclass(frozen=True)
class _Drift:
    """A calibration that drifts: a slow random function of time (three sinusoids per axis, periods
    of one to ten minutes), zero at the trial's start, whose RMS change over the first minute is
    ``deg_per_min`` (:data:`DRIFT_SCALE` makes it so, measured over 400 draws)."""

    amplitudes_deg: Array  # (2 axes, 3 components)
    freqs_hz: Array
    phases: Array
    start_s: float

    @classmethod
    def draw(cls, rng: np.random.Generator, deg_per_min: float, start_ns: int) -> _Drift:
        freqs = rng.uniform(1 / 600, 1 / 60, size=(2, 3))
        # a sinusoid of amplitude a changes by about a * 2 pi f * 60 s per minute at its steepest
        spread = rng.uniform(0.5, 1.5, size=(2, 3))
        amplitudes = DRIFT_SCALE * deg_per_min / (3 * 2 * math.pi * freqs * 60.0) * spread
        return cls(amplitudes, freqs, rng.uniform(0, 2 * math.pi, size=(2, 3)), start_ns / 1e9)

    def at_many(self, t_ns: IntArray) -> Array:
        """The drift at each of ``t_ns``: shape ``(n, 2)`` degrees."""
        t_s = (np.asarray(t_ns, dtype=np.float64) / 1e9)[:, None, None]
        phase = 2 * math.pi * self.freqs_hz * t_s + self.phases
        start = 2 * math.pi * self.freqs_hz * self.start_s + self.phases
        return np.asarray((self.amplitudes_deg * (np.sin(phase) - np.sin(start))).sum(axis=2))


class SimulatedMocap:
    """The robot's rigid-body pose as motion capture reports it.

    The body is held so that its tip (``robot.tip_m``) is at the tip track's point, pointing into the
    screen, tilted ``tilt_deg`` upwards (the hands are below the tip), with a slow wobble of a few
    degrees; each reported position carries ``marker_noise_mm`` of Gaussian noise per axis.
    """

    def __init__(
        self,
        screen: Screen,
        robot: RobotGeometry,
        seed: int,
        tilt_deg: float = 12.0,
        wobble_deg: float = 1.5,
        marker_noise_mm: float = 0.2,
    ) -> None:
        self.screen = screen
        self.robot = robot
        self._rng = np.random.default_rng(seed)
        self._wobble = _Wobble.draw(self._rng, wobble_deg)
        self._tilt_deg = tilt_deg
        self._noise_m = marker_noise_mm / 1000.0

    def rotation(self, t_ns: int) -> Array:
        """The body's true rotation at ``t_ns``: -Z into the screen, +Y towards screen-up."""
        yaw_deg, pitch_deg = self._wobble.at(t_ns)
        into = -self.screen.normal
        forward = _deflect(into, self.screen.x_axis, yaw_deg, pitch_deg - self._tilt_deg)
        return look_rotation(forward, -self.screen.y_axis)

    def true_pose(self, tip_track: PointTrack3, t_ns: int) -> Pose:
        """The body pose whose tip is exactly at the tip track's point."""
        return body_pose_for_tip(self.screen, self.robot, np.asarray(tip_track.at(t_ns)), self.rotation(t_ns))

    def sample(self, tip_track: PointTrack3, t_ns: int) -> tuple[Vec3, Quat, bool]:
        """``(position_m, orientation_xyzw, valid)`` as the mocap system would report them."""
        pose = self.true_pose(tip_track, t_ns)
        p = pose.translation + self._rng.normal(0.0, self._noise_m, size=3)
        return (float(p[0]), float(p[1]), float(p[2])), matrix_to_quat(pose.rotation), True

    # --- many samples at once (the batch simulator) ---------------------------------------------

    def rotations_many(self, t_ns: IntArray) -> Array:
        """:meth:`rotation` at each of ``t_ns``: shape ``(n, 3, 3)``."""
        wobble = self._wobble.at_many(t_ns)
        into = -self.screen.normal
        u, v = _perpendicular_basis(into, self.screen.x_axis)
        yaw = np.tan(np.radians(wobble[:, 0]))
        pitch = np.tan(np.radians(wobble[:, 1] - self._tilt_deg))
        forward = normalise(into + yaw[:, None] * u + pitch[:, None] * v)
        return look_rotation_many(forward, -self.screen.y_axis)

    def true_poses_many(self, tip_track: PointTrackMany, t_ns: IntArray) -> tuple[Array, Array]:
        """:meth:`true_pose` at each of ``t_ns``: ``(rotations (n, 3, 3), translations_m (n, 3))``."""
        rotations = self.rotations_many(t_ns)
        tip_world = to_world_m_many(self.screen, tip_track.at_many(t_ns))
        return rotations, tip_world - matvec(rotations, self.robot.tip_m)

    def prepare_many(self, t_ns: IntArray) -> MocapBlock:
        """What :meth:`sample` at each of ``t_ns`` does not take from the tip track: the body's
        rotations and the marker noise (drawn now, in order, as one call per sample would)."""
        rotations = self.rotations_many(t_ns)
        noise = self._rng.normal(0.0, self._noise_m, size=(len(t_ns), 3))
        return MocapBlock(
            np.asarray(t_ns, dtype=np.int64),
            matrix_to_quat_many(rotations),
            matvec(rotations, self.robot.tip_m),
            noise,
        )

    def positions_many(self, block: MocapBlock, tip_track: PointTrackMany, start: int = 0) -> Array:
        """The reported positions (m) of ``block``'s samples from index ``start`` on, with the tip
        where ``tip_track`` has it: may be called again when the track has changed."""
        tip_world = to_world_m_many(self.screen, tip_track.at_many(block.t_ns[start:]))
        return np.asarray(tip_world - block.tip_offsets_m[start:] + block.noise_m[start:])

    def sample_many(
        self, tip_track: PointTrackMany, t_ns: IntArray
    ) -> tuple[Array, Array, NDArray[np.bool_]]:
        """:meth:`sample` at each of ``t_ns`` (in order, drawing the same noise as one call per
        sample): ``(positions_m (n, 3), orientations_xyzw (n, 4), valid (n,))``."""
        block = self.prepare_many(t_ns)
        return self.positions_many(block, tip_track), block.orientations_xyzw, np.ones(len(t_ns), dtype=bool)


@dataclass(frozen=True)
class MocapBlock:
    """Samples of :class:`SimulatedMocap` prepared ahead: their times, reported orientations, the
    tip's offset from the body origin (``rotation @ tip_m``) and the marker noise."""

    t_ns: IntArray
    orientations_xyzw: Array
    tip_offsets_m: Array
    noise_m: Array


class SimulatedEyeTracker:
    """The robot-mounted remote eye tracker: a gaze ray in the tracker's frame, with its faults.

    The ray starts at the participant's eyes (``eye_position_mm``, screen mm, z in front of the
    screen; the head sways a few mm) and points at the true gaze point, turned by a per-trial
    calibration offset and per-sample noise. Blinks, short losses and long losses (the head out of
    the tracking box) make samples invalid: ``(None, None, False, None)``.

    Optional faults (``TrackerFaults``, 0 = off): the offset grows towards the screen's edges
    (``offset_gradient_deg`` at the edge, in a direction drawn per trial) and drifts within a trial
    (``drift_deg_per_min``); and the tracker, mounted on the robot, loses the eyes while the robot
    moves faster than ``reach_loss_speed_mm_s`` (a reach or a swing), judged from the body's
    position since the previous sample.
    """

    def __init__(
        self,
        screen: Screen,
        robot: RobotGeometry,
        eye_position_mm: Vec3,
        faults: TrackerFaults | None = None,
        seed: int = 0,
        head_sway_mm: float = 4.0,
    ) -> None:
        self.screen = screen
        self.robot = robot
        self.eye_position_mm = eye_position_mm
        self.faults = faults = faults or TrackerFaults()
        self._seed = seed
        streams = np.random.default_rng(seed).spawn(5)
        self._noise_rng, blink_rng, loss_rng, long_rng, misc_rng = streams
        f = faults
        self._blinks = Outages(
            blink_rng,
            _poisson_gap(f.blink_per_min),
            lambda rng: float(rng.uniform(f.blink_min_ms, f.blink_max_ms)) / 1e3,
        )
        self._losses = Outages(
            loss_rng,
            _poisson_gap(f.loss_per_min),
            _lognormal(f.loss_median_ms / 1e3, 0.6, f.loss_min_ms / 1e3, f.loss_max_ms / 1e3),
        )
        self._long_losses = Outages(
            long_rng,
            _uniform(f.long_loss_every_min_s, f.long_loss_every_max_s),
            _lognormal(f.long_loss_median_s, 0.5, 0.2, 4.0),
        )
        self._sway = _Wobble.draw(misc_rng, 1.0)
        self._sway_mm = head_sway_mm
        self._pupil_phase = float(misc_rng.uniform(0, 2 * math.pi))
        self.offset_deg: tuple[float, float] = (0.0, 0.0)
        self._gradient: Array | None = None
        self._drift: _Drift | None = None
        self._last_position: tuple[int, Array] | None = None
        self.start_trial(0)

    def start_trial(self, trial: int, start_ns: int = 0) -> None:
        """Draw the calibration offset of ``trial`` (a new calibration each trial, at ``start_ns``)."""
        rng = np.random.default_rng([self._seed, trial, 7])
        magnitude = self.faults.offset_deg * math.exp(0.3 * float(rng.standard_normal()))
        angle = float(rng.uniform(0, 2 * math.pi))
        self.offset_deg = (magnitude * math.cos(angle), magnitude * math.sin(angle))
        f = self.faults
        # drawn after the offset, from the same per-trial stream: without them nothing changes
        self._gradient = (
            f.offset_gradient_deg * rng.uniform(-1.0, 1.0, size=(2, 2)) if f.offset_gradient_deg > 0 else None
        )
        self._drift = _Drift.draw(rng, f.drift_deg_per_min, start_ns) if f.drift_deg_per_min > 0 else None

    def offsets_many(self, gaze_mm: Array, t_ns: IntArray) -> Array:
        """The calibration offset (degrees, per axis) at each gaze point and time: ``(n, 2)``."""
        out = np.tile(np.asarray(self.offset_deg, dtype=np.float64), (len(t_ns), 1))
        if self._gradient is not None:
            half = np.array([self.screen.width_mm / 2, self.screen.height_mm / 2])
            rel = np.clip((np.asarray(gaze_mm, dtype=np.float64) - half) / half, -1.5, 1.5)
            out += rel @ self._gradient.T
        if self._drift is not None:
            out += self._drift.at_many(t_ns)
        return out

    def _moving_fast(self, positions_m: Array, t_ns: IntArray) -> NDArray[np.bool_]:
        """Whether the robot moved faster than ``reach_loss_speed_mm_s`` since the previous sample."""
        limit = self.faults.reach_loss_speed_mm_s
        t = np.asarray(t_ns, dtype=np.int64)
        if limit <= 0 or not len(t):
            return np.zeros(len(t), dtype=bool)
        prev_t, prev_p = self._last_position or (int(t[0]), positions_m[0])
        ts = np.concatenate([[prev_t], t])
        ps = np.vstack([prev_p, positions_m])
        dt_s = np.maximum(np.diff(ts), 1) / 1e9
        speed_mm_s = 1000.0 * np.linalg.norm(np.diff(ps, axis=0), axis=1) / dt_s
        self._last_position = (int(t[-1]), np.array(positions_m[-1], dtype=np.float64))
        return np.asarray(speed_mm_s > limit)

    def eye_mm(self, t_ns: int) -> Array:
        """Where the eyes are at ``t_ns`` (screen mm)."""
        sx, sy = self._sway.at(t_ns)
        x, y, z = self.eye_position_mm
        return np.array([x + self._sway_mm * sx, y + self._sway_mm * sy, z])

    def valid_at(self, t_ns: int) -> bool:
        """Whether the eyes are tracked at ``t_ns`` (all three fault processes are consulted)."""
        blink = self._blinks.covers(t_ns)
        loss = self._losses.covers(t_ns)
        away = self._long_losses.covers(t_ns)
        return not (blink or loss or away)

    def sample(
        self, gaze_track: PointTrack2, pose: Pose, t_ns: int
    ) -> tuple[Vec3 | None, Vec3 | None, bool, float | None]:
        """``(origin_mm, direction, valid, pupil_mm)`` in the tracker frame, given the true body pose."""
        noise = self._noise_rng.normal(0.0, self.faults.noise_deg_rms / math.sqrt(2), size=2)
        fast = self.faults.reach_loss_speed_mm_s > 0 and bool(
            self._moving_fast(np.asarray(pose.translation)[None, :], np.array([t_ns]))[0]
        )
        if not self.valid_at(t_ns) or fast:
            return None, None, False, None
        eye_mm = self.eye_mm(t_ns)
        gx, gy = gaze_track.at(t_ns)
        eye_m = self.screen.to_world_m(eye_mm)
        target_m = self.screen.to_world_m(np.array([gx, gy, 0.0]))
        d = (target_m - eye_m) / np.linalg.norm(target_m - eye_m)
        ox, oy = self.offset_deg  # plain, unless the offset varies over the screen or in time
        if self._gradient is not None or self._drift is not None:
            ox, oy = self.offsets_many(np.array([[gx, gy]]), np.array([t_ns]))[0]
        d = _deflect(d, self.screen.x_axis, ox + noise[0], oy + noise[1])
        origin_mm, direction = self.robot.ray_to_tracker(pose, eye_m, d)
        pupil_mm = 3.5 + 0.3 * math.sin(2 * math.pi * 0.05 * t_ns / 1e9 + self._pupil_phase)
        return _vec3(origin_mm), _vec3(direction), True, pupil_mm

    def sample_many(
        self, gaze_track: PointTrackMany, rotations: Array, translations_m: Array, t_ns: IntArray
    ) -> tuple[Array, Array, NDArray[np.bool_], Array]:
        """:meth:`sample` at each of ``t_ns`` (ascending, less than 5 s apart), given the true body
        poses: ``(origins_mm (n, 3), directions (n, 3), valid (n,), pupil_mm (n,))``, NaN rows
        where invalid. Draws the same noise and outages as one call per sample."""
        n = len(t_ns)
        noise = self._noise_rng.normal(0.0, self.faults.noise_deg_rms / math.sqrt(2), size=(n, 2))
        blink = self._blinks.covers_many(t_ns)
        loss = self._losses.covers_many(t_ns)
        away = self._long_losses.covers_many(t_ns)
        valid = ~(blink | loss | away | self._moving_fast(np.asarray(translations_m), t_ns))
        sway = self._sway.at_many(t_ns)
        x, y, z = self.eye_position_mm
        eye_mm = np.stack([x + self._sway_mm * sway[:, 0], y + self._sway_mm * sway[:, 1], np.full(n, z)], -1)
        gaze = gaze_track.at_many(t_ns)
        eye_m = to_world_m_many(self.screen, eye_mm)
        target_m = to_world_m_many(self.screen, np.column_stack([gaze, np.zeros(n)]))
        d = normalise(target_m - eye_m)
        right = self.screen.x_axis
        u = normalise(right - dot(d, right)[:, None] * d)
        v = np.cross(d, u)
        offset = self.offsets_many(gaze, t_ns)
        yaw = np.tan(np.radians(offset[:, 0] + noise[:, 0]))
        pitch = np.tan(np.radians(offset[:, 1] + noise[:, 1]))
        d = normalise(d + yaw[:, None] * u + pitch[:, None] * v)
        # world -> tracker: the inverse of body ∘ mount
        tracker_rot = np.einsum("nij,jk->nik", rotations, self.robot.tracker.rotation)
        tracker_pos = matvec(rotations, self.robot.tracker.translation) + translations_m
        origin_mm = 1000.0 * np.einsum("nji,nj->ni", tracker_rot, eye_m - tracker_pos)
        direction = np.einsum("nji,nj->ni", tracker_rot, d)
        pupil = 3.5 + 0.3 * np.sin(2 * math.pi * 0.05 * np.asarray(t_ns) / 1e9 + self._pupil_phase)
        origin_mm[~valid] = np.nan
        direction[~valid] = np.nan
        return origin_mm, direction, valid, np.where(valid, pupil, np.nan)


def _vec3(a: Array) -> Vec3:
    return (float(a[0]), float(a[1]), float(a[2]))


#: The mean marker residual a simulated frame reports (Motive reports one per rigid body), metres.
SIM_MEAN_ERROR_M = 0.0002


def simulated_pose(
    t_ns: int,
    frame: int,
    body_id: int,
    body_name: str,
    position_m: Vec3,
    orientation_xyzw: Quat,
    valid: bool,
    device_offset_ns: int,
    seq: int = 0,
) -> RigidBodyPose:
    """One simulated motion-capture frame, as the live simulated OptiTrack and the batch simulator
    both publish it: the device clock ``device_offset_ns`` ahead of the session's."""
    return RigidBodyPose(
        t_ns=t_ns,
        seq=seq,
        device_t_ns=t_ns + device_offset_ns,
        frame_number=frame,
        body_id=body_id,
        body_name=body_name,
        position_m=position_m,
        orientation_xyzw=orientation_xyzw,
        mean_error_m=SIM_MEAN_ERROR_M if valid else 0.0,
        valid=valid,
    )


def simulated_gaze_ray(
    t_ns: int,
    origin_mm: Vec3 | None,
    direction: Vec3 | None,
    valid: bool,
    pupil_mm: float | None,
    device_offset_ns: int,
    seq: int = 0,
) -> GazeRay:
    """One simulated eye-tracker sample, as the live simulated eye tracker and the batch simulator
    both publish it: the device clock ``device_offset_ns`` ahead of the session's; an invalid
    sample carries no ray and no pupil."""
    if not valid:
        return GazeRay(
            t_ns=t_ns,
            seq=seq,
            device_t_ns=t_ns + device_offset_ns,
            origin_mm=None,
            direction=None,
            valid=False,
        )
    return GazeRay(
        t_ns=t_ns,
        seq=seq,
        device_t_ns=t_ns + device_offset_ns,
        origin_mm=origin_mm,
        direction=direction,
        valid=True,
        pupil_mm=pupil_mm,
    )
