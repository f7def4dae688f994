"""The fusion role: robot pose + gaze ray → gaze point and tip position on the screen.

Every eye-tracker sample gives one ``fusion/gaze`` sample (same ``t_ns``), computed with the newest
robot pose received; every pose gives one ``fusion/tip`` sample. The bus has already rejected samples
out of range or far ahead of the session clock; a pose whose orientation still cannot be made a
rotation, and a result beyond :data:`~runtime.messages.MAX_ABS_MM` (a ray grazing the screen), give
an invalid sample, never an exception or an absurd valid one.
"""

from __future__ import annotations

import bisect
import time
from collections import deque
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from runtime import keys
from runtime.bus import Bus, Inbox
from runtime.clock import wake_interval_s
from runtime.config import robot_geometry, screen_geometry
from runtime.geometry import (
    Array,
    Pose,
    RobotGeometry,
    Screen,
)
from runtime.geometry_vectorised import intersect_many, matvec, quat_to_matrix_many, to_screen_mm_many
from runtime.messages import MAX_ABS_MM, GazeRay, RigidBodyPose, ScreenGaze, TipPosition
from runtime.role import RoleContext

#: Poses kept to find the one at a gaze sample's time: 200 s of session time at 120 Hz, so that a
#: gaze stream that is seconds (real) behind the poses at 20x on a loaded machine still finds its
#: pose (512 poses, 0.2 s of real time at 20x, lost it and fused a different point).
POSE_HISTORY = 24_000
#: A gaze sample is fused with the newest pose taken at least this long before it (session ns).
#: The choice is then deterministic (the same whatever order the streams arrive in, so a replay
#: fuses exactly what the live session fused) without waiting for the next pose: at 120 Hz the
#: pose 10 ms back has nearly always arrived, and the robot moves < 5 mm in 10 ms.
POSE_LAG_NS = 10_000_000
#: A gaze sample waits for that pose while poses keep coming (a loaded machine delivers them late,
#: and a gaze fused with an older pose would differ from its replay); it is fused without it once
#: no pose has arrived for this long (real seconds: no pose stream, or it stopped)...
GAZE_HOLD_S = 0.5
#: ... or once it has waited this long in all (real seconds), which bounds the held samples; far
#: beyond any lag of a live pose stream (3 s, the bound before, was reached at 20x on a loaded
#: machine, and the gaze was fused with a stale pose).
GAZE_HOLD_MAX_S = 30.0


def bounded(*values_mm: float) -> bool:
    """Whether every value is one a message can carry (finite, within ±MAX_ABS_MM)."""
    return all(abs(v) <= MAX_ABS_MM for v in values_mm)  # False for NaN too


def tip_position(
    t_ns: int, source_seq: int, tip_mm: tuple[float, float, float] | None, seq: int = 0
) -> TipPosition:
    """Fusion's tip sample for the pose ``source_seq`` (``None``: no tip), as the live role and the
    batch simulator both publish it."""
    if tip_mm is None:
        return TipPosition(
            t_ns=t_ns, seq=seq, x_mm=0.0, y_mm=0.0, z_mm=0.0, valid=False, source_seq=source_seq
        )
    x, y, z = tip_mm
    return TipPosition(t_ns=t_ns, seq=seq, x_mm=x, y_mm=y, z_mm=z, valid=True, source_seq=source_seq)


def screen_gaze(
    t_ns: int,
    source_seq: int,
    point_mm: tuple[float, float] | None,
    eye_distance_mm: float | None = None,
    on_screen: bool = False,
    seq: int = 0,
) -> ScreenGaze:
    """Fusion's gaze point for the gaze ray ``source_seq`` (``None``: the ray meets no screen point),
    as the live role and the batch simulator both publish it."""
    if point_mm is None:
        return ScreenGaze(
            t_ns=t_ns, seq=seq, x_mm=None, y_mm=None, valid=False, on_screen=False, source_seq=source_seq
        )
    return ScreenGaze(
        t_ns=t_ns,
        seq=seq,
        x_mm=point_mm[0],
        y_mm=point_mm[1],
        valid=True,
        on_screen=on_screen,
        eye_distance_mm=eye_distance_mm,
        source_seq=source_seq,
    )


class Fusion:
    """Pure computation of the fused samples. Each gaze sample is fused with the newest pose
    taken at least :data:`POSE_LAG_NS` before it (by ``t_ns``), so the result does not depend on
    arrival order."""

    def __init__(self, screen: Screen, robot: RobotGeometry):
        self.screen, self.robot = screen, robot
        self.pose: Pose | None = None
        # lists, not deques: bisect indexes them (a deque's middle costs O(n)); trimmed in halves
        self._times: list[int] = []
        self._poses: list[Pose | None] = []

    @property
    def pose_horizon_ns(self) -> int | None:
        return self._times[-1] if self._times else None

    def pose_at(self, t_ns: int) -> Pose | None:
        i = bisect.bisect_right(self._times, t_ns)
        return self._poses[i - 1] if i > 0 else None

    def on_pose(self, msg: RigidBodyPose) -> TipPosition:
        return self.on_poses([msg])[0]

    def on_gaze(self, msg: GazeRay) -> ScreenGaze:
        return self.on_gazes([msg])[0]

    def on_poses(self, msgs: Sequence[RigidBodyPose]) -> list[TipPosition]:
        """One tip sample per pose, in order, computed at once (numpy's cost per call, paid
        per batch instead of per sample, was most of fusion's time at 20x); each pose is kept
        for the gaze samples of its time."""
        if not msgs:
            return []
        q = np.array([m.orientation_xyzw for m in msgs], dtype=np.float64)
        p = np.array([m.position_m for m in msgs], dtype=np.float64)
        norm = np.einsum("ni,ni->n", q, q)
        usable = np.array([m.valid for m in msgs]) & np.isfinite(norm) & (norm >= 1e-12)
        q[~usable] = (0.0, 0.0, 0.0, 1.0)  # computed, then not used: no rotation to make of it
        rotations = quat_to_matrix_many(q)
        tips = self.tips_many(rotations, p)
        out: list[TipPosition] = []
        for i, (msg, ok, tip) in enumerate(zip(msgs, usable.tolist(), tips.tolist(), strict=True)):
            pose = Pose(rotations[i], p[i]) if ok else None
            if not self._times or msg.t_ns >= self._times[-1]:
                self._times.append(msg.t_ns)
                self._poses.append(pose)
            self.pose = pose
            if pose is None or not bounded(*tip):
                out.append(tip_position(msg.t_ns, msg.seq, None))
            else:
                out.append(tip_position(msg.t_ns, msg.seq, (tip[0], tip[1], tip[2])))
        if len(self._times) > 2 * POSE_HISTORY:
            del self._times[:POSE_HISTORY], self._poses[:POSE_HISTORY]
        return out

    def on_gazes(self, msgs: Sequence[GazeRay]) -> list[ScreenGaze]:
        """One gaze point per ray, in order, each with the newest pose taken at least
        :data:`POSE_LAG_NS` before it, computed at once."""
        rows: list[int] = []
        rotations, positions, origins, directions = [], [], [], []
        for i, msg in enumerate(msgs):
            pose = self.pose_at(msg.t_ns - POSE_LAG_NS)
            if msg.valid and msg.origin_mm is not None and msg.direction is not None and pose is not None:
                rows.append(i)
                rotations.append(pose.rotation)
                positions.append(pose.translation)
                origins.append(msg.origin_mm)
                directions.append(msg.direction)
        fused: dict[int, tuple[float, float, float, bool]] = {}
        if rows:
            points, distance, hit, on = self.gaze_many(
                np.array(rotations), np.array(positions), np.array(origins), np.array(directions)
            )
            for k, i in enumerate(rows):
                if hit[k]:
                    fused[i] = (float(points[k, 0]), float(points[k, 1]), float(distance[k]), bool(on[k]))
        out: list[ScreenGaze] = []
        for i, msg in enumerate(msgs):
            f = fused.get(i)
            if f is None:
                out.append(screen_gaze(msg.t_ns, msg.seq, None))
            else:
                out.append(screen_gaze(msg.t_ns, msg.seq, (f[0], f[1]), f[2], f[3]))
        return out

    # --- many samples at once (the batch simulator) ---------------------------------------------

    @staticmethod
    def pose_matrices(orientations_xyzw: Array) -> Array:
        """The rotation matrices fusion builds from reported orientations, ``(n, 3, 3)``."""
        return quat_to_matrix_many(orientations_xyzw)

    def tips_many(self, rotations: Array, positions_m: Array) -> Array:
        """The tip in screen mm for each valid reported pose, ``(n, 3)`` (as :meth:`on_pose`)."""
        return to_screen_mm_many(self.screen, matvec(rotations, self.robot.tip_m) + positions_m)

    def gaze_many(
        self, rotations: Array, positions_m: Array, origins_mm: Array, directions: Array
    ) -> tuple[Array, Array, NDArray[np.bool_], NDArray[np.bool_]]:
        """Gaze rays met with the screen, each with the newest pose before it (as :meth:`on_gaze`):
        ``(points_mm (n, 2), eye_distance_mm (n,), valid (n,), on_screen (n,))``; rays with NaN
        rows are invalid."""
        mount = self.robot.tracker
        tracker_rot = np.einsum("nij,jk->nik", rotations, mount.rotation)
        tracker_pos = matvec(rotations, mount.translation) + positions_m
        origin_m = matvec(tracker_rot, origins_mm / 1000.0) + tracker_pos
        direction_w = matvec(tracker_rot, directions)
        with np.errstate(invalid="ignore"):
            points, distance, hit = intersect_many(self.screen, origin_m, direction_w)
            x, y = points[:, 0], points[:, 1]
            hit &= (np.abs(x) <= MAX_ABS_MM) & (np.abs(y) <= MAX_ABS_MM) & (np.abs(distance) <= MAX_ABS_MM)
            on = hit & (x >= 0.0) & (x <= self.screen.width_mm) & (y >= 0.0) & (y <= self.screen.height_mm)
        return points[:, :2], distance, hit, on


#: Samples taken from the inbox at once: the main loop checks in between batches (a backlog of
#: thousands on a loaded machine must not look like a hung loop).
TAKE_AT_ONCE = 256


def main(ctx: RoleContext) -> int:
    fusion = Fusion(screen_geometry(ctx.config), robot_geometry(ctx.config))
    held: deque[tuple[float, GazeRay]] = deque()  # gaze samples waiting for their pose
    last_pose_s: float | None = None  # when the newest pose arrived (monotonic)
    with ctx.open_bus() as bus:
        tip_pub = bus.publisher(keys.FUSION_TIP)
        gaze_pub = bus.publisher(keys.FUSION_GAZE)
        inbox: Inbox[RigidBodyPose | GazeRay] = bus.inbox(keys.OPTITRACK_POSE, keys.EYETRACKER_GAZE)
        bus.set_state("ready")
        # A pass costs numpy's and zenoh's price per call whatever its size: at most one pass a
        # wake interval (as the simulated devices wake), so a stream of single samples (NatNet's
        # one frame a packet, at 10x) is taken in batches, not paid for sample by sample.
        wake_s = wake_interval_s(ctx.clock.time_scale)
        passed_s = 0.0
        while not ctx.stop.is_set():
            rest_s = passed_s + wake_s - time.monotonic()
            if rest_s > 0:
                ctx.stop.wait(rest_s)
            batch = inbox.take(timeout_s=0.05 if held else 0.1, limit=TAKE_AT_ONCE)
            passed_s = time.monotonic()
            # what one batch gives is published as one batch per stream (a backlog is worked
            # through at a fraction of the bus's per-sample cost), tips before the gaze
            tips: list[TipPosition] = []
            gazes: list[ScreenGaze] = []
            now_s = time.monotonic()
            poses = [m for m in batch if isinstance(m, RigidBodyPose)]
            if poses:
                last_pose_s = now_s
                for msg, tip in zip(poses, fusion.on_poses(poses), strict=True):
                    tips.append(tip)
                    if msg.valid and not tip.valid:
                        bus.fault("unusable_pose", f"fusion: pose seq {msg.seq} gives no tip on the screen")
            held.extend((now_s, m) for m in batch if isinstance(m, GazeRay))
            release_gaze(fusion, held, gazes, bus, last_pose_s)
            tip_pub.publish_many(tips)
            gaze_pub.publish_many(gazes)
    return 0


def release_gaze(
    fusion: Fusion,
    held: deque[tuple[float, GazeRay]],
    out: list[ScreenGaze],
    bus: Bus,
    last_pose_s: float | None,
) -> None:
    """Fuse the held gaze samples whose pose has arrived, in order, into ``out``; without it only
    once the pose stream has gone quiet (``GAZE_HOLD_S``) or the sample has waited
    ``GAZE_HOLD_MAX_S``."""
    now_s = time.monotonic()
    ready: list[GazeRay] = []
    horizon = fusion.pose_horizon_ns
    poses_coming = last_pose_s is not None and now_s - last_pose_s < GAZE_HOLD_S
    patience_s = GAZE_HOLD_MAX_S if poses_coming else GAZE_HOLD_S
    while held:
        since_s, gaze = held[0]
        waiting = horizon is None or horizon < gaze.t_ns - POSE_LAG_NS
        if waiting and now_s - since_s < patience_s:
            break
        held.popleft()
        ready.append(gaze)
    for fused in fusion.on_gazes(ready):
        if not fused.valid:
            bus.count("gaze_invalid")
        out.append(fused)
