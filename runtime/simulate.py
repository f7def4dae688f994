"""Batch simulation: whole simulated studies without zenoh, as fast as the machine allows.

``blockcopy simulate --participants 16 --trials 3 --seed 0 --out DIR`` plays every simulated
participant's session in one process (one process per core, a ``spawn`` pool over participants)
and writes the same recordings a live session of the same config writes: one MCAP file per trial
under ``DIR/<participant>/<session>/<NN>-<trial>.mcap``, the same channels, schemas, metadata keys
(``source`` ``batch``) and message objects.

Like the launcher, this module composes the roles; it passes between them the message objects that
would travel on zenoh, with the live roles' semantics:

- the devices sample on session-time tickers from 0: motion capture at ``roles.optitrack.rate_hz``,
  the eye tracker at ``roles.eyetracker.rate_hz``, the game state at ``game.state_rate_hz``; each
  stream has its own ``seq`` from 0 for the whole session (as a live publisher);
- every message reaches its subscribers :data:`LATENCY_NS` after its ``t_ns``; that is also its
  ``log_time`` in the recording;
- the game is fed fusion's tip (one per pose) and the handle events (at the commands' ``at_ns``)
  that have reached it, in ``t_ns`` order, then steps and publishes its state; the participant
  sees each running state as it arrives and every game event;
- a trial is prepared (its file opened) 1 s into the session or 0.2 s after the previous trial
  ended, started 0.2 s later, and ended 0.2 s after ``trial_complete`` (the launcher's pause).

Device samples are computed by the live backends' device models (``SimulatedMocap``,
``SimulatedEyeTracker``, ``Fusion``), in small vectorised batches: the poses between two game
states (they feed the game), and the gaze of every half second (nothing in a session without a
predictor reads it back). The participant publishes every command at least 30 ms ahead of its
start, so a batch never needs a command that is not yet known.

Seeds: participant ``k`` (``S01`` is 1) plays with ``roles.participant.seed = 1000 × seed + k``,
exactly as a live session with that seed; trial ``i``'s game seed is drawn from
``(seed, k, i)``. The same seed gives byte-identical files.
"""

from __future__ import annotations

import heapq
import logging
import math
import multiprocessing
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from runtime import keys
from runtime.config import SessionConfig, TrialConfig, load_config, load_config_text
from runtime.keys import SessionKeys
from runtime.messages import (
    ClockOffset,
    GameEvent,
    GameState,
    GazeRay,
    GazeSegment,
    HandleCommand,
    HandleEvent,
    Message,
    ScreenGaze,
    SessionEvent,
    TipPosition,
    TipSegment,
    encode,
)
from runtime.recording import RecordingWriter, trial_file_name
from runtime.schema import ConfigError

log = logging.getLogger(__name__)

MS = 1_000_000
S = 1_000_000_000
#: Transport delay of every message: its ``log_time`` is ``t_ns`` plus this.
LATENCY_NS = 1 * MS
FIRST_PREPARE_NS = 1 * S
START_AFTER_PREPARE_NS = 200 * MS
END_AFTER_COMPLETE_NS = 200 * MS
PREPARE_AFTER_END_NS = 200 * MS
#: The eye tracker and fusion's gaze are evaluated every this many game states.
GAZE_BLOCK_STATES = 60
#: Motion-capture samples prepared at once (recomputed from a new tip movement's start on).
POSE_BLOCK = 120
#: Poses kept between gaze blocks for fusion to pair gaze samples with (covers POSE_LAG_NS).
POSES_KEPT = 16
#: MCAP chunk size of batch recordings (fewer, larger chunks than live: nothing is flushed early).
CHUNK_BYTES = 4 * 1024 * 1024
PARTICIPANT_SEED_STRIDE = 1000
#: The data streams each role publishes (its ``<role>/clock`` measurements name them).
ROLE_STREAMS: dict[str, tuple[tuple[str, str], ...]] = {
    "recorder": (),
    "game": (keys.GAME_EVENTS, keys.GAME_STATE),
    "optitrack": (keys.OPTITRACK_POSE,),
    "eyetracker": (keys.EYETRACKER_GAZE,),
    "handle": (keys.HANDLE_EVENTS,),
    "fusion": (keys.FUSION_GAZE, keys.FUSION_TIP),
    "participant": (keys.PARTICIPANT_GAZE, keys.PARTICIPANT_HANDLE, keys.PARTICIPANT_TIP),
}


class SimulationError(Exception):
    """A batch simulation that cannot run: the message says what to change."""


# --- what to simulate ------------------------------------------------------------------------


def participant_id(index: int) -> str:
    """``S01`` for participant 1."""
    return f"S{index:02d}"


def participant_seed(seed: int, index: int) -> int:
    """``roles.participant.seed`` of participant ``index`` (from 1) in a study of ``seed``."""
    return PARTICIPANT_SEED_STRIDE * seed + index


def trial_seed(seed: int, participant: int, trial: int) -> int:
    """The game seed of trial ``trial`` (from 0) of participant ``participant`` (from 1)."""
    return int(np.random.SeedSequence([seed, participant, trial]).generate_state(1)[0])


def study_trials(seed: int, participant: int, trials: int, practice: bool) -> list[TrialConfig]:
    """``trial1..trialN``, after a ``practice`` trial when asked."""
    names = (["practice"] if practice else []) + [f"trial{i + 1}" for i in range(trials)]
    return [
        TrialConfig(name, trial_seed(seed, participant, i), practice=practice and i == 0)
        for i, name in enumerate(names)
    ]


def participant_config(
    base: SessionConfig, index: int, seed: int, trials: int, practice: bool
) -> SessionConfig:
    """The resolved config of participant ``index``'s session (what its recordings carry)."""
    who = participant_id(index)
    session = replace(
        base.session,
        participant=who,
        session_id=f"{who}-batch-seed{seed}",
        trials=study_trials(seed, index, trials, practice),
    )
    assert base.roles.participant is not None
    person = replace(base.roles.participant, seed=participant_seed(seed, index))
    return replace(base, session=session, roles=replace(base.roles, participant=person))


def check_config(config: SessionConfig) -> None:
    """Raise :class:`SimulationError` unless every role of ``config`` can be simulated in batch."""
    r = config.roles
    missing = [
        n
        for n in ("game", "optitrack", "eyetracker", "handle", "fusion", "participant")
        if getattr(r, n) is None
    ]
    if missing:
        raise SimulationError(f"{config.source}: roles {missing} are needed for a batch simulation")
    assert r.optitrack is not None and r.eyetracker is not None and r.handle is not None
    backends = {
        "optitrack": r.optitrack.backend,
        "eyetracker": r.eyetracker.backend,
        "handle": r.handle.backend,
    }
    wrong = {k: v for k, v in backends.items() if v != "simulated"}
    if wrong:
        raise SimulationError(f"{config.source}: backends {wrong}: a batch simulation needs 'simulated'")
    if r.optitrack.transport != "direct":
        raise SimulationError(
            f"{config.source}: roles.optitrack.transport {r.optitrack.transport!r}: needs 'direct'"
        )
    if r.predictor is not None:
        raise SimulationError(f"{config.source}: roles.predictor cannot run in a batch simulation; remove it")


# --- one participant's session -----------------------------------------------------------------


@dataclass(frozen=True)
class TrialDone:
    """Progress report of one finished trial."""

    participant: str
    trial_name: str
    path: str
    session_s: float
    messages: int
    completed: bool


class _Ticks:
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

    samples: Any  # devices.simulated.MocapBlock (imported lazily)
    rotations: np.ndarray  # fusion's matrices of the reported orientations
    positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    tips: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    next: int = 0
    dirty_ns: int | None = None  # recompute positions from this time on

    def __post_init__(self) -> None:
        n = len(self.samples.t_ns)
        self.positions, self.tips = np.zeros((n, 3)), np.zeros((n, 3))


class BatchSession:
    """One simulated participant's whole session, composed in this process."""

    def __init__(self, config: SessionConfig, out_dir: Path, report: Callable[[TrialDone], None]) -> None:
        from devices.eyetracker import SIM_DEVICE_OFFSET_NS as EYE_OFFSET
        from devices.fusion import POSE_LAG_NS, Fusion
        from devices.handle import SIM_DEVICE_OFFSET_NS as HANDLE_OFFSET
        from devices.optitrack import SIM_DEVICE_OFFSET_NS as MOCAP_OFFSET
        from devices.participant.model import SimulatedParticipant, load_population
        from devices.participant.tracks import GazeTrack, TipTrack
        from devices.simulated import SimulatedEyeTracker, SimulatedMocap
        from game.role import TrialRunner, game_params
        from runtime.config import robot_geometry, screen_geometry

        check_config(config)
        r = config.roles
        assert r.participant and r.optitrack and r.eyetracker
        self.config, self.report = config, report
        s = config.session
        assert s.session_id is not None
        self.session_dir = out_dir / s.participant / s.session_id
        self._keys = SessionKeys(s.session_id)
        self._offsets = (MOCAP_OFFSET, EYE_OFFSET, HANDLE_OFFSET)
        seed = r.participant.seed
        traits = load_population(r.participant.profile).draw_for(seed)
        screen, robot = screen_geometry(config), robot_geometry(config)
        self.participant = SimulatedParticipant(
            traits,
            seed=seed,
            screen_width_mm=config.screen.width_mm,
            screen_height_mm=config.screen.height_mm,
            eye_position_mm=r.participant.eye_position_mm,
        )
        self.tip_track, self.gaze_track = TipTrack(), GazeTrack()  # what the device processes rebuild
        self.mocap = SimulatedMocap(screen, robot, seed=1000 + seed)
        self.eye_mocap = SimulatedMocap(screen, robot, seed=1000 + seed)  # the eye tracker's own
        self.tracker = SimulatedEyeTracker(
            screen, robot, r.participant.eye_position_mm, traits.tracker_faults(), seed=2000 + seed
        )
        self.fusion = Fusion(screen, robot)
        self._pose_lag_ns = POSE_LAG_NS
        self.runner = TrialRunner(game_params(config), self._on_game_event)
        self.body_name = str(r.optitrack.rigid_body)
        self.body_id = r.optitrack.rigid_body if isinstance(r.optitrack.rigid_body, int) else 1
        self.pose_ticks, self.gaze_ticks = _Ticks(r.optitrack.rate_hz), _Ticks(r.eyetracker.rate_hz)
        self.state_ticks = _Ticks(config.game.state_rate_hz)
        self._seq: dict[str, int] = {}
        self._key_cache: dict[tuple[str, str], str] = {}
        self._order = 0
        self._buffer: list[tuple[int, int, str, Message]] = []
        self._writer: RecordingWriter | None = None
        self._handles: list[tuple[int, int, HandleCommand]] = []
        self._inputs: list[TipPosition | HandleEvent] = []
        self._poses: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (t, rotations, positions)
        self._block: _PoseBlock | None = None
        self._complete_ns: int | None = None
        from runtime.clocksync import SYNC_PERIOD_S

        self._clock_period_ns = round(SYNC_PERIOD_S * s.time_scale * S)  # live: every 5 s of real time
        self._next_clock_ns = 0
        self.files: list[Path] = []
        self.failures: list[str] = []

    # --- publishing ---------------------------------------------------------------------------

    def _key(self, stream: tuple[str, str]) -> str:
        key = self._key_cache.get(stream)
        if key is None:
            key = self._key_cache[stream] = self._keys.data(*stream)
        return key

    def _publish(self, stream: tuple[str, str], msg: Message) -> Message:
        """Stamp the stream's next ``seq`` (as a live publisher does) and queue it for the file."""
        key = self._key(stream)
        seq = self._seq.get(key, 0)
        self._seq[key] = seq + 1
        stamped = msgspec.structs.replace(msg, seq=seq)
        self._queue(key, stamped)
        return stamped

    def _next_seq(self, stream: tuple[str, str], n: int) -> int:
        key = self._key(stream)
        first = self._seq.get(key, 0)
        self._seq[key] = first + n
        return first

    def _queue(self, key: str, msg: Message) -> None:
        if self._writer is not None:
            self._order += 1
            self._buffer.append((msg.t_ns + LATENCY_NS, self._order, key, msg))

    def _flush(self) -> None:
        writer = self._writer
        if writer is not None:
            self._buffer.sort(key=lambda item: (item[0], item[1]))
            for log_ns, _, key, msg in self._buffer:
                writer.write_raw(key, type(msg).__name__, encode(msg), log_ns, msg)
        self._buffer.clear()

    def _clock_offsets(self, t_ns: int) -> None:
        """Every role's clock measurement, as each role's bus publishes it: in one process there is
        one clock, so every offset and round trip is 0."""
        for role in self.config.roles.enabled():
            own = (role, keys.CLOCK_STREAM)
            published = sorted(self._key(k) for k in (*ROLE_STREAMS.get(role, ()), own))
            self._publish(
                own,
                ClockOffset(
                    t_ns=t_ns,
                    role=role,
                    host="batch",
                    offset_ns=0,
                    previous_offset_ns=0,
                    rtt_ns=0,
                    keys=published,
                ),
            )

    def _session_event(self, t_ns: int, kind: str, detail: str = "") -> None:
        self._publish(keys.LAUNCHER_EVENTS, SessionEvent(t_ns=t_ns, kind=kind, detail=detail))  # type: ignore[arg-type]

    def _on_game_event(self, event: GameEvent) -> None:
        stamped = self._publish(keys.GAME_EVENTS, event)
        assert isinstance(stamped, GameEvent)
        self.participant.on_event(stamped)
        if stamped.kind == "trial_complete":
            self._complete_ns = stamped.t_ns

    # --- devices ------------------------------------------------------------------------------

    def _devices_until(self, t_ns: int) -> None:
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
            event = HandleEvent(t_ns=t, device_t_ns=t + self._offsets[2], kind=command.kind)
            stamped = self._publish(keys.HANDLE_EVENTS, event)
            assert isinstance(stamped, HandleEvent)
            self._inputs.append(stamped)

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
        from devices.simulated import simulated_pose

        ts = block.samples.t_ns[start:end].tolist()
        positions = block.positions[start:end].tolist()
        quats = block.samples.orientations_xyzw[start:end].tolist()
        tips = block.tips[start:end].tolist()
        self._poses.append(
            (block.samples.t_ns[start:end], block.rotations[start:end], block.positions[start:end])
        )
        first = self._next_seq(keys.OPTITRACK_POSE, end - start)
        tip_first = self._next_seq(keys.FUSION_TIP, end - start)
        pose_key, tip_key = self._key(keys.OPTITRACK_POSE), self._key(keys.FUSION_TIP)
        offset = self._offsets[0]
        for i, t in enumerate(ts):
            seq = first + i
            if self._writer is not None:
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
                self._queue(pose_key, pose)
            x, y, z = tips[i]
            tip = TipPosition(t_ns=t, seq=tip_first + i, x_mm=x, y_mm=y, z_mm=z, valid=True, source_seq=seq)
            self._queue(tip_key, tip)
            self._inputs.append(tip)
        block.next = end

    def _gaze_until(self, t_ns: int) -> None:
        """The eye tracker's samples up to ``t_ns`` and fusion's gaze points for them."""
        ts = self.gaze_ticks.until(t_ns)
        if not len(ts) or not self._poses:
            return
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
        ray_first = self._next_seq(keys.EYETRACKER_GAZE, len(ts))
        gaze_first = self._next_seq(keys.FUSION_GAZE, len(ts))
        ray_key, gaze_key = self._key(keys.EYETRACKER_GAZE), self._key(keys.FUSION_GAZE)
        if self._writer is None:
            return
        offset = self._offsets[1]
        for i, t in enumerate(ts.tolist()):
            seq = ray_first + i
            if valid[i]:
                ray = GazeRay(
                    t_ns=t,
                    seq=seq,
                    device_t_ns=t + offset,
                    origin_mm=tuple(origins[i].tolist()),
                    direction=tuple(directions[i].tolist()),
                    valid=True,
                    pupil_mm=float(pupil[i]),
                )
            else:
                ray = GazeRay(
                    t_ns=t, seq=seq, device_t_ns=t + offset, origin_mm=None, direction=None, valid=False
                )
            if hit[i]:
                x, y = points[i].tolist()
                gaze = ScreenGaze(
                    t_ns=t,
                    seq=gaze_first + i,
                    x_mm=x,
                    y_mm=y,
                    valid=True,
                    on_screen=bool(on[i]),
                    eye_distance_mm=float(distance[i]),
                    source_seq=seq,
                )
            else:
                gaze = ScreenGaze(
                    t_ns=t,
                    seq=gaze_first + i,
                    x_mm=None,
                    y_mm=None,
                    valid=False,
                    on_screen=False,
                    source_seq=seq,
                )
            self._queue(ray_key, ray)
            self._queue(gaze_key, gaze)

    # --- the game and the participant -----------------------------------------------------------

    def _feed_game(self, t_ns: int) -> None:
        """Every input that has reached the game by ``t_ns``, in ``t_ns`` order."""
        arrived = [m for m in self._inputs if m.t_ns + LATENCY_NS <= t_ns]
        if arrived:
            self._inputs = [m for m in self._inputs if m.t_ns + LATENCY_NS > t_ns]
            self.runner.feed(list(arrived), now_s=t_ns / 1e9)  # the game's hold runs on session time

    def _participant(self, state: GameState, t_ns: int) -> None:
        for command in self.participant.update(state, t_ns):
            if isinstance(command, GazeSegment):
                self.gaze_track.add(self._publish(keys.PARTICIPANT_GAZE, command))  # type: ignore[arg-type]
            elif isinstance(command, TipSegment):
                self.tip_track.add(self._publish(keys.PARTICIPANT_TIP, command))  # type: ignore[arg-type]
                block = self._block
                if block is not None:
                    dirty = block.dirty_ns
                    block.dirty_ns = command.start_ns if dirty is None else min(dirty, command.start_ns)
            else:
                stamped = self._publish(keys.PARTICIPANT_HANDLE, command)
                assert isinstance(stamped, HandleCommand)
                heapq.heappush(self._handles, (stamped.at_ns, stamped.seq, stamped))

    # --- trials -------------------------------------------------------------------------------

    def _open(self, index: int, trial: TrialConfig) -> None:
        cfg = self.config
        meta = {
            "study": cfg.session.study,
            "participant": cfg.session.participant,
            "session": str(cfg.session.session_id),
            "trial": str(index),
            "trial_name": trial.name,
            "seed": str(trial.seed),
            "practice": "true" if trial.practice else "false",
            "source": "batch",
            "replayed_from": "",
            "time_scale": "inf",
            "epoch_ns": "0",
            "config": cfg.to_json(),
        }
        path = self.session_dir / trial_file_name(index, trial.name)
        self._writer = RecordingWriter(
            path, meta, config_yaml=cfg.to_yaml(), chunk_size=CHUNK_BYTES, monotonic_ns=lambda: 0
        )
        self.files.append(path)

    def _close(self, trial: TrialConfig, start_ns: int, end_ns: int) -> None:
        writer = self._writer
        assert writer is not None
        self._flush()
        writer.close()
        self._writer = None
        messages = sum(s.messages for s in writer.stats.values())
        completed = self._complete_ns is not None
        self.report(
            TrialDone(
                self.config.session.participant,
                trial.name,
                str(writer.path),
                (end_ns - start_ns) / 1e9,
                messages,
                completed,
            )
        )

    def run(self) -> list[Path]:
        """Play every trial of the session; return the recordings written."""
        self.session_dir.mkdir(parents=True, exist_ok=True)
        (self.session_dir / "config.yaml").write_text(self.config.to_yaml())
        trials = self.config.session.trials
        timeout_ns = round(self.config.session.trial_timeout_s * S)
        index, stage, due_ns, start_ns, placed = 0, "prepare", FIRST_PREPARE_NS, 0, 0
        self._session_event(0, "session_start")
        while index < len(trials):
            t = self.state_ticks.next_ns
            self.state_ticks.k += 1
            if t >= self._next_clock_ns:
                self._clock_offsets(t)
                self._next_clock_ns += self._clock_period_ns
            self._devices_until(t)
            self._feed_game(t)
            control = t >= due_ns
            if control or self.state_ticks.k % GAZE_BLOCK_STATES == 0:
                self._gaze_until(t)
                self._flush()
            if control:
                trial = trials[index]
                if stage == "prepare":
                    self._open(index, trial)
                    stage, due_ns = "start", t + START_AFTER_PREPARE_NS
                elif stage == "start":
                    self._complete_ns = None
                    self.tracker.start_trial(index)
                    self._session_event(t, "trial_start", trial.name)
                    self.runner.start_trial(index, trial.seed, t + LATENCY_NS)
                    stage, due_ns, start_ns = "run", t + timeout_ns, t
                elif stage == "run":
                    self.failures.append(f"{trial.name}: nothing placed for {timeout_ns / S:.0f} s")
                    log.warning(
                        "%s %s: abandoned after %.0f s without a placement",
                        self.config.session.participant,
                        trial.name,
                        timeout_ns / S,
                    )
                    stage, due_ns = "end", t
                if stage == "end" and t >= due_ns:
                    self._session_event(t, "trial_end", trial.name)
                    self.runner.end_trial()
                    self._close(trial, start_ns, t)
                    index, stage, due_ns = index + 1, "prepare", t + PREPARE_AFTER_END_NS
            self.runner.step(t)
            state = self.runner.state(t)
            self._publish(keys.GAME_STATE, state)
            if stage == "run" and self._complete_ns is not None:
                stage, due_ns = "end", max(t, self._complete_ns + END_AFTER_COMPLETE_NS)
            elif stage == "run" and state.placed != placed:
                due_ns = t + timeout_ns  # the timeout bounds standing still, as in a live session
            placed = state.placed
            if state.running:
                self._participant(state, t + LATENCY_NS)
        self._session_event(self.state_ticks.next_ns, "session_end")
        return self.files


# --- many sessions ---------------------------------------------------------------------------

_progress_queue: Any = None


def _init_worker(progress: Any) -> None:
    global _progress_queue
    _progress_queue = progress


def _report(done: TrialDone) -> None:
    if _progress_queue is not None:
        _progress_queue.put(done)


@dataclass(frozen=True)
class SessionJob:
    """One participant's session, as handed to a worker process."""

    config_json: str
    out_dir: str


@dataclass(frozen=True)
class SessionResult:
    files: list[str]
    failures: list[str]


def run_session(job: SessionJob, report: Callable[[TrialDone], None] | None = None) -> SessionResult:
    """Play one session (in a worker process or in this one)."""
    from runtime.config import load_config_json

    session = BatchSession(load_config_json(job.config_json), Path(job.out_dir), report or _report)
    files = session.run()
    return SessionResult([str(p) for p in files], session.failures)


def study_jobs(
    base: SessionConfig, participants: int, trials: int, seed: int, practice: bool, out: Path
) -> list[SessionJob]:
    """Every participant's session of a study."""
    check_config(base)
    return [
        SessionJob(participant_config(base, k, seed, trials, practice).to_json(), str(out))
        for k in range(1, participants + 1)
    ]


def run_study(
    jobs: list[SessionJob], workers: int, report: Callable[[TrialDone], None]
) -> list[SessionResult]:
    """Run ``jobs`` on ``workers`` processes (1: in this process), calling ``report`` per trial."""
    if workers <= 1 or len(jobs) <= 1:
        return [run_session(job, report) for job in jobs]
    ctx = multiprocessing.get_context("spawn")
    progress = ctx.Queue()
    with ctx.Pool(min(workers, len(jobs)), initializer=_init_worker, initargs=(progress,)) as pool:
        pending = pool.map_async(run_session, jobs, chunksize=1)
        reported = 0
        while not pending.ready():
            pending.wait(0.1)
            while not progress.empty():
                report(progress.get())
                reported += 1
        results = pending.get()
        # a report put just before its worker finished may still be in the queue's pipe
        expected = sum(len(r.files) for r in results)
        while reported < expected:
            report(progress.get(timeout=30))
            reported += 1
    return results


def base_config(path: Path | None) -> SessionConfig:
    """The study's config: ``path``, or the defaults."""
    return load_config(path) if path is not None else load_config_text("{}", "<defaults>")


def simulate_main(
    participants: int,
    trials: int,
    seed: int,
    out: Path,
    config: Path | None,
    practice: bool,
    workers: int | None,
) -> int:
    """``blockcopy simulate``: write a whole simulated study under ``out``; 0 when every trial completed."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    console = Console(stderr=True)
    if participants < 1 or trials < 1 or seed < 0:
        console.print(
            f"simulate: need participants >= 1, trials >= 1, seed >= 0; got {participants}, {trials}, {seed}"
        )
        return 2
    try:
        jobs = study_jobs(base_config(config), participants, trials, seed, practice, out)
    except (SimulationError, ConfigError) as err:
        console.print(f"simulate: {err}")
        return 2
    n_workers = workers or min(os.cpu_count() or 1, participants)
    total = participants * (trials + (1 if practice else 0))
    done: list[TrialDone] = []
    t0 = time.perf_counter()
    columns = (
        TextColumn("simulating"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("trials"),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=console) as bar:
        task = bar.add_task("trials", total=total)

        def report(d: TrialDone) -> None:
            done.append(d)
            bar.advance(task)

        results = run_study(jobs, n_workers, report)
    wall_s = time.perf_counter() - t0
    study_s = sum(d.session_s for d in done)
    messages = sum(d.messages for d in done)
    failures = [f for r in results for f in r.failures] + [
        f"{d.participant} {d.trial_name}: incomplete" for d in done if not d.completed
    ]
    console.print(
        f"{len(done)} trials, {messages:,} messages, {study_s / 60:.1f} min of study time in {wall_s:.1f} s "
        f"({study_s / wall_s:.0f}x real time, {n_workers} workers) under {out}"
    )
    for f in failures:
        console.print(f"simulate: {f}")
    return 0 if not failures else 1
