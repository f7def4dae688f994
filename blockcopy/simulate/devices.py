"""The simulated devices of a batch session, computed in small vectorised blocks by the live
backends' device models (``SimulatedMocap``, ``SimulatedEyeTracker``, ``Fusion``): the poses between
two game states (fusion's tips of them feed the game), and the gaze of every half second (nothing in
a session without a predictor reads it back). They sample on session-time tickers from 0, motion
capture at ``roles.optitrack.rate_hz`` and the eye tracker at ``roles.eyetracker.rate_hz``, with
the live simulated backends' device clocks and seeds.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from blockcopy.simulate.channels import LATENCY_NS, SimulatedBus
from devices.fusion import POSE_LAG_NS, Fusion, screen_gaze, tip_position
from devices.participant.population import ParticipantParams
from devices.participant.tracks import GazeTrack, TipTrack
from devices.simulated import (
    EYETRACKER_DEVICE_OFFSET_NS,
    HANDLE_DEVICE_OFFSET_NS,
    MOCAP_DEVICE_OFFSET_NS,
    MocapBlock,
    SimulatedEyeTracker,
    SimulatedMocap,
    eyetracker_seed,
    mocap_seed,
    simulated_gaze_ray,
    simulated_pose,
)
from runtime import keys
from runtime.config import SessionConfig, robot_geometry, screen_geometry
from runtime.messages import (
    GazeSegment,
    HandleCommand,
    HandleEvent,
    ScreenGaze,
    TipPosition,
    TipSegment,
)

#: Motion-capture samples prepared at once (recomputed from a new tip movement's start on).
POSE_BLOCK = 120
#: Poses kept between gaze blocks for fusion to pair gaze samples with (covers POSE_LAG_NS).
POSES_KEPT = 16


class Ticks:
    """The times of a drift-free ticker from 0 (as :class:`runtime.clock.Ticker`)."""

    def __init__(self, rate_hz: float) -> None:
        self.period_ns = 1e9 / rate_hz
        self.k = 0

    @property
    def next_ns(self) -> int:
        return round(self.k * self.period_ns)

    def take(self, n: int) -> np.ndarray[Any, np.dtype[np.int64]]:
        """The next ``n`` ticks."""
        ks = np.arange(self.k, self.k + n, dtype=np.int64)
        self.k += n
        return np.round(ks * self.period_ns).astype(np.int64)

    def until(self, t_ns: int) -> np.ndarray[Any, np.dtype[np.int64]]:
        """Every tick not yet taken at or before ``t_ns``."""
        last = math.floor(t_ns / self.period_ns) + 1
        while last > self.k and round((last - 1) * self.period_ns) > t_ns:
            last -= 1
        while round(last * self.period_ns) <= t_ns:
            last += 1
        ks = np.arange(self.k, max(self.k, last), dtype=np.int64)
        self.k = max(self.k, last)
        return np.round(ks * self.period_ns).astype(np.int64)


@dataclass
class _PoseBlock:
    """Motion-capture samples prepared ahead, and fusion's view of them."""

    samples: MocapBlock
    rotations: np.ndarray  # fusion's matrices of the reported orientations
    positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    tips: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    next: int = 0
    dirty_ns: int | None = None  # recompute positions from this time on

    def __post_init__(self) -> None:
        n = len(self.samples.t_ns)
        self.positions, self.tips = np.zeros((n, 3)), np.zeros((n, 3))


class SimulatedDevices:
    """Motion capture, eye tracker, handle and fusion of one simulated participant's session."""

    def __init__(self, config: SessionConfig, bus: SimulatedBus, traits: ParticipantParams) -> None:
        r = config.roles
        assert r.participant and r.optitrack and r.eyetracker
        self.bus = bus
        seed = r.participant.seed
        screen, robot = screen_geometry(config), robot_geometry(config)
        self.tip_track, self.gaze_track = TipTrack(), GazeTrack()  # what the device processes rebuild
        self.mocap = SimulatedMocap(screen, robot, seed=mocap_seed(seed))
        self.eye_mocap = SimulatedMocap(screen, robot, seed=mocap_seed(seed))  # the eye tracker's own
        self.tracker = SimulatedEyeTracker(
            screen, robot, r.participant.eye_position_mm, traits.tracker_faults(), seed=eyetracker_seed(seed)
        )
        self.fusion = Fusion(screen, robot)
        self._pose_lag_ns = POSE_LAG_NS
        self.body_name = str(r.optitrack.rigid_body)
        self.body_id = r.optitrack.rigid_body if isinstance(r.optitrack.rigid_body, int) else 1
        self.pose_ticks, self.gaze_ticks = Ticks(r.optitrack.rate_hz), Ticks(r.eyetracker.rate_hz)
        self._handles: list[tuple[int, int, HandleCommand]] = []
        self.inputs: list[TipPosition | HandleEvent] = []  # the game's, not yet delivered
        self._poses: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (t, rotations, positions)
        self._block: _PoseBlock | None = None

    def command(self, command: GazeSegment | TipSegment | HandleCommand) -> None:
        """Publish one of the participant's commands and hand it to the device that carries it out."""
        bus = self.bus
        if isinstance(command, GazeSegment):
            self.gaze_track.add(bus.publish(keys.PARTICIPANT_GAZE, command))  # type: ignore[arg-type]
        elif isinstance(command, TipSegment):
            self.tip_track.add(bus.publish(keys.PARTICIPANT_TIP, command))  # type: ignore[arg-type]
            block = self._block
            if block is not None:
                dirty = block.dirty_ns
                block.dirty_ns = command.start_ns if dirty is None else min(dirty, command.start_ns)
        else:
            stamped = bus.publish(keys.PARTICIPANT_HANDLE, command)
            assert isinstance(stamped, HandleCommand)
            heapq.heappush(self._handles, (stamped.at_ns, stamped.seq, stamped))

    def arrived(self, t_ns: int) -> list[TipPosition | HandleEvent]:
        """The game's inputs that have reached it by ``t_ns``, taken from those pending."""
        arrived = [m for m in self.inputs if m.t_ns + LATENCY_NS <= t_ns]
        if arrived:
            self.inputs = [m for m in self.inputs if m.t_ns + LATENCY_NS > t_ns]
        return arrived

    def until(self, t_ns: int) -> None:
        """Poses (and fusion's tips) and handle events up to ``t_ns``; the tips and events become
        the game's inputs."""
        while True:
            block = self._pose_block()
            done = block.next
            end = int(np.searchsorted(block.samples.t_ns, t_ns, side="right"))
            if end > done:
                self._publish_poses(block, done, end)
            if end < len(block.samples.t_ns):
                break
        while self._handles and self._handles[0][0] <= t_ns:
            at_ns, _, command = heapq.heappop(self._handles)
            t = max(at_ns, 0)
            event = HandleEvent(t_ns=t, device_t_ns=t + HANDLE_DEVICE_OFFSET_NS, kind=command.kind)
            stamped = self.bus.publish(keys.HANDLE_EVENTS, event)
            assert isinstance(stamped, HandleEvent)
            self.inputs.append(stamped)

    def _pose_block(self) -> _PoseBlock:
        """The prepared poses holding the next sample, their positions up to date with the tip."""
        block = self._block
        if block is None or block.next == len(block.samples.t_ns):
            samples = self.mocap.prepare_many(self.pose_ticks.take(POSE_BLOCK))
            block = self._block = _PoseBlock(samples, self.fusion.pose_matrices(samples.orientations_xyzw))
            block.dirty_ns = -1
        if block.dirty_ns is not None:
            start = max(block.next, int(np.searchsorted(block.samples.t_ns, block.dirty_ns)))
            positions = self.mocap.positions_many(block.samples, self.tip_track, start)
            block.positions[start:] = positions
            block.tips[start:] = self.fusion.tips_many(block.rotations[start:], positions)
            block.dirty_ns = None
        return block

    def _publish_poses(self, block: _PoseBlock, start: int, end: int) -> None:
        ts = block.samples.t_ns[start:end].tolist()
        positions = block.positions[start:end].tolist()
        quats = block.samples.orientations_xyzw[start:end].tolist()
        tips = block.tips[start:end].tolist()
        self._poses.append(
            (block.samples.t_ns[start:end], block.rotations[start:end], block.positions[start:end])
        )
        first = self.bus.next_seq(keys.OPTITRACK_POSE, end - start)
        tip_first = self.bus.next_seq(keys.FUSION_TIP, end - start)
        pose_key, tip_key = self.bus.key(keys.OPTITRACK_POSE), self.bus.key(keys.FUSION_TIP)
        offset = MOCAP_DEVICE_OFFSET_NS
        for i, t in enumerate(ts):
            seq = first + i
            if self.bus.recording:
                pose = simulated_pose(
                    t,
                    seq,
                    self.body_id,
                    self.body_name,
                    tuple(positions[i]),
                    tuple(quats[i]),
                    True,
                    offset,
                    seq,
                )
                self.bus.queue(pose_key, pose)
            x, y, z = tips[i]
            tip = tip_position(t, seq, (x, y, z), seq=tip_first + i)
            self.bus.queue(tip_key, tip)
            self.inputs.append(tip)
        block.next = end

    def gaze_until(self, t_ns: int) -> list[ScreenGaze]:
        """The eye tracker's samples up to ``t_ns`` and fusion's gaze points for them (returned:
        those of a trial being recorded)."""
        ts = self.gaze_ticks.until(t_ns)
        if not len(ts) or not self._poses:
            return []
        rotations, translations = self.eye_mocap.true_poses_many(self.tip_track, ts)
        origins, directions, valid, pupil = self.tracker.sample_many(
            self.gaze_track, rotations, translations, ts
        )
        pose_t = np.concatenate([p[0] for p in self._poses])
        pose_r = np.concatenate([p[1] for p in self._poses])
        pose_p = np.concatenate([p[2] for p in self._poses])
        # the pose fusion pairs with each gaze sample: the newest taken POSE_LAG_NS before it
        at = np.searchsorted(pose_t, ts - self._pose_lag_ns, side="right") - 1
        known = at >= 0
        at = np.maximum(at, 0)
        points, distance, hit, on = self.fusion.gaze_many(pose_r[at], pose_p[at], origins, directions)
        hit &= known & valid
        keep = max(0, len(pose_t) - POSES_KEPT)
        self._poses = [(pose_t[keep:], pose_r[keep:], pose_p[keep:])]
        ray_first = self.bus.next_seq(keys.EYETRACKER_GAZE, len(ts))
        gaze_first = self.bus.next_seq(keys.FUSION_GAZE, len(ts))
        ray_key, gaze_key = self.bus.key(keys.EYETRACKER_GAZE), self.bus.key(keys.FUSION_GAZE)
        if not self.bus.recording:
            return []
        out: list[ScreenGaze] = []
        offset = EYETRACKER_DEVICE_OFFSET_NS
        for i, t in enumerate(ts.tolist()):
            seq = ray_first + i
            ok = bool(valid[i])
            ray = simulated_gaze_ray(
                t,
                tuple(origins[i].tolist()) if ok else None,
                tuple(directions[i].tolist()) if ok else None,
                ok,
                float(pupil[i]) if ok else None,
                offset,
                seq,
            )
            if hit[i]:
                x, y = points[i].tolist()
                gaze = screen_gaze(t, seq, (x, y), float(distance[i]), bool(on[i]), seq=gaze_first + i)
            else:
                gaze = screen_gaze(t, seq, None, seq=gaze_first + i)
            self.bus.queue(ray_key, ray)
            self.bus.queue(gaze_key, gaze)
            out.append(gaze)
        return out
