"""One simulated participant's whole session, composed in one process: the participant, the
simulated devices (:mod:`blockcopy.simulate.devices`), the game's trial runner and the bus's stand-in
(:mod:`blockcopy.simulate.channels`), passing between them the message objects that would travel
on zenoh, with the live roles' semantics:

- the game state is published at ``game.state_rate_hz`` in session time from 0;
- the game is fed fusion's tip (one per pose) and the handle events (at the commands' ``at_ns``)
  that have reached it, in ``t_ns`` order, then steps and publishes its state; the participant
  sees each running state as it arrives and every game event;
- a trial is prepared (its file opened) 1 s into the session or 0.2 s after the previous trial
  ended, started 0.2 s later, and ended 0.2 s after ``trial_complete`` (the launcher's pause); a
  trial in which nothing is placed for ``session.trial_timeout_s`` is abandoned, as live.

The participant publishes every command at least 30 ms ahead of its start, so a device block never
needs a command that is not yet known.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
from threadpoolctl import threadpool_limits

from assist.policy import AssistPolicy
from blockcopy.simulate.channels import LATENCY_NS, S, SimulatedBus
from blockcopy.simulate.devices import SimulatedDevices, Ticks
from blockcopy.simulate.plan import check_config
from devices.participant.model import SimulatedParticipant, load_population
from game.runner import TrialRunner, actuator_params, game_params
from predictor.live import LivePredictor
from predictor.role import load_live_predictor
from runtime import keys
from runtime.clocksync import SYNC_PERIOD_S
from runtime.config import SessionConfig, TrialConfig
from runtime.messages import AssistCommand, AssistResponse, GameEvent, GameState, IntentPrediction, RobotTip
from runtime.recording import SessionMetadata, trial_file_name

log = logging.getLogger(__name__)

MS = 1_000_000
FIRST_PREPARE_NS = 1 * S
START_AFTER_PREPARE_NS = 200 * MS
END_AFTER_COMPLETE_NS = 200 * MS
PREPARE_AFTER_END_NS = 200 * MS
#: The eye tracker and fusion's gaze are evaluated every this many game states.
GAZE_BLOCK_STATES = 60


@dataclass(frozen=True)
class TrialDone:
    """Progress report of one finished trial."""

    participant: str
    trial_name: str
    path: str
    session_s: float
    messages: int
    completed: bool


class BatchSession:
    """One simulated participant's whole session, composed in this process."""

    def __init__(self, config: SessionConfig, out_dir: Path, report: Callable[[TrialDone], None]) -> None:
        check_config(config)
        r = config.roles
        assert r.participant is not None
        self.config, self.report = config, report
        s = config.session
        assert s.session_id is not None
        self.session_dir = out_dir / s.participant / s.session_id
        seed = r.participant.seed
        traits = load_population(r.participant.profile).draw_for(seed)
        self.participant = SimulatedParticipant(
            traits,
            seed=seed,
            screen_width_mm=config.screen.width_mm,
            screen_height_mm=config.screen.height_mm,
            eye_position_mm=r.participant.eye_position_mm,
        )
        self.bus = SimulatedBus(config)
        self.devices = SimulatedDevices(config, self.bus, traits)
        self.assist: _Assistance | None = _Assistance(config, self.bus) if config.assisted else None
        self.runner = TrialRunner(
            game_params(config),
            self._on_game_event,
            actuator_params(config),
            self._on_robot_tip,
        )
        self.state_ticks = Ticks(config.game.state_rate_hz)
        self._complete_ns: int | None = None
        self._clock_period_ns = round(SYNC_PERIOD_S * s.time_scale * S)  # live: every 5 s of real time
        self._next_clock_ns = 0
        self.files: list[Path] = []
        self.failures: list[str] = []

    def _on_game_event(self, event: GameEvent) -> None:
        stamped = self.bus.publish(keys.GAME_EVENTS, event)
        assert isinstance(stamped, GameEvent)
        self.participant.on_event(stamped)
        if stamped.kind == "trial_complete":
            self._complete_ns = stamped.t_ns

    def _on_robot_tip(self, robot: RobotTip) -> None:
        self.bus.publish(keys.GAME_ROBOT, robot)

    # --- the game and the participant -----------------------------------------------------------

    def _feed_game(self, t_ns: int) -> None:
        """Every input that has reached the game by ``t_ns``, in ``t_ns`` order."""
        arrived: list[Any] = list(self.devices.arrived(t_ns))
        if self.assist is not None:
            arrived += self.assist.arrived(t_ns)
        if arrived:
            self.runner.feed(arrived, now_s=t_ns / 1e9, now_ns=t_ns)  # the game's hold runs on session time

    def _participant(self, state: GameState, t_ns: int) -> None:
        for command in self.participant.update(state, t_ns):
            if isinstance(command, AssistResponse):
                self.bus.publish(keys.PARTICIPANT_RESPONSE, msgspec.structs.replace(command, t_ns=t_ns))
            else:
                self.devices.command(command)

    # --- trials -------------------------------------------------------------------------------

    def _open(self, index: int, trial: TrialConfig) -> None:
        cfg = self.config
        meta = SessionMetadata(
            study=cfg.session.study,
            participant=cfg.session.participant,
            session=str(cfg.session.session_id),
            trial=index,
            trial_name=trial.name,
            seed=trial.seed,
            practice=trial.practice,
            source="batch",
            time_scale=math.inf,
            epoch_ns=0,
            config=cfg.to_json(),
            extra=cfg.recording_extra(index),
        )
        path = self.session_dir / trial_file_name(index, trial.name)
        self.bus.open(path, meta)
        self.files.append(path)

    def _close(self, trial: TrialConfig, start_ns: int, end_ns: int) -> None:
        writer = self.bus.close()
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
        if self.assist is None:
            return self._run()
        # One BLAS thread, as the live predictor role: its matrices are small, and a second thread
        # spinning on a busy machine turns each product into milliseconds (measured: 10 ms a call).
        with threadpool_limits(1):
            return self._run()

    def _run(self) -> list[Path]:
        self.session_dir.mkdir(parents=True, exist_ok=True)
        (self.session_dir / "config.yaml").write_text(self.config.to_yaml())
        trials = self.config.session.trials
        timeout_ns = round(self.config.session.trial_timeout_s * S)
        index, stage, due_ns, start_ns, placed = 0, "prepare", FIRST_PREPARE_NS, 0, 0
        self.bus.session_event(0, "session_start")
        while index < len(trials):
            t = self.state_ticks.next_ns
            self.state_ticks.k += 1
            if t >= self._next_clock_ns:
                self.bus.clock_offsets(t)
                self._next_clock_ns += self._clock_period_ns
            self.devices.until(t)
            self._feed_game(t)
            control = t >= due_ns
            if self.assist is not None:  # the predictor reads every gaze sample as it comes
                self.assist.on_gaze(self.devices.gaze_until(t))
            if control or self.state_ticks.k % GAZE_BLOCK_STATES == 0:
                self.devices.gaze_until(t)
                self.bus.flush()
            if control:
                trial = trials[index]
                if stage == "prepare":
                    self._open(index, trial)
                    stage, due_ns = "start", t + START_AFTER_PREPARE_NS
                elif stage == "start":
                    self._complete_ns = None
                    self.devices.tracker.start_trial(index, t)
                    self.bus.session_event(t, "trial_start", trial.name)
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
                    self.bus.session_event(t, "trial_end", trial.name)
                    self.runner.end_trial()
                    self._close(trial, start_ns, t)
                    index, stage, due_ns = index + 1, "prepare", t + PREPARE_AFTER_END_NS
            self.runner.step(t)
            state = self.runner.state(t)
            self.bus.publish(keys.GAME_STATE, state)
            if self.assist is not None:
                self.assist.on_state(state)
            if stage == "run" and self._complete_ns is not None:
                stage, due_ns = "end", max(t, self._complete_ns + END_AFTER_COMPLETE_NS)
            elif stage == "run" and state.placed != placed:
                due_ns = t + timeout_ns  # the timeout bounds standing still, as in a live session
            placed = state.placed
            if state.running:
                self._participant(state, t + LATENCY_NS)
        self.bus.session_event(self.state_ticks.next_ns, "session_end")
        return self.files


class _Assistance:
    """The predictor and the assistance role of an assisted session, in this process: each game
    state and gaze sample as they would reach them, their predictions and commands published,
    and the commands delivered to the game :data:`LATENCY_NS` after they were sent."""

    def __init__(self, config: SessionConfig, bus: SimulatedBus) -> None:
        role = config.roles.predictor
        assert role is not None and role.model != "auto", "resolve model: auto before the batch session"
        self.bus = bus
        self.predictor: LivePredictor = load_live_predictor(Path(role.model))
        self.policy = AssistPolicy(config)
        self._pending: list[AssistCommand] = []

    def arrived(self, t_ns: int) -> list[AssistCommand]:
        due = [c for c in self._pending if c.t_ns + LATENCY_NS <= t_ns]
        if due:
            self._pending = [c for c in self._pending if c.t_ns + LATENCY_NS > t_ns]
        return due

    def _send(self, command: AssistCommand | None) -> None:
        if command is not None:
            stamped = self.bus.publish(keys.ASSIST_COMMAND, command)
            assert isinstance(stamped, AssistCommand)
            self._pending.append(stamped)

    def on_state(self, state: GameState) -> None:
        self.predictor.on_state(state)
        self._send(self.policy.on_state(state))

    def on_gaze(self, gazes: list[Any]) -> None:
        for gaze in gazes:
            prediction = self.predictor.on_gaze(gaze)
            if prediction is None:
                continue
            stream = keys.INTENT_PICK if prediction.action == "pick" else keys.INTENT_PLACE
            stamped = self.bus.publish(stream, prediction)
            assert isinstance(stamped, IntentPrediction)
            self._send(self.policy.on_prediction(stamped))
