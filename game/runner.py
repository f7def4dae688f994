"""One trial after another on the block-copy engine, fed by the inputs that reach the game: the
part of the game role that draws nothing and does no I/O, shared by the live game role and the
batch simulator (whose workers then never import pygame).

Inputs from two streams with their own latencies (fusion's tip, the handle's events) give the
same events whenever the same samples arrive: a handle event is applied once the tip of its
moment is known (see :meth:`TrialRunner.feed`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

import msgspec

from game.actuator import Actuator, ActuatorParams
from game.engine import BlockCopyGame
from game.params import GameParams
from runtime.config import SessionConfig
from runtime.messages import (
    AssistCommand,
    GameEvent,
    GameState,
    HandleEvent,
    IntentPrediction,
    RobotTip,
    TipPosition,
)

Input = TipPosition | HandleEvent | IntentPrediction | AssistCommand

#: Real seconds without a tip sample after which the tip stream counts as silent: a handle event then
#: no longer waits for a tip sample as new as it (no tip stream, or fusion has stopped).
HANDLE_HOLD_S = 0.5


def game_params(config: SessionConfig) -> GameParams:
    """The engine's parameters from the session's ``game`` and ``screen`` sections."""
    g, screen = config.game, config.screen
    return GameParams(
        screen_width_mm=screen.width_mm,
        screen_height_mm=screen.height_mm,
        rows=g.rows,
        cols=g.cols,
        pre_completed=g.pre_completed,
        gripper_s=g.gripper_s,
        pick_radius_mm=g.pick_radius_mm,
        place_radius_mm=g.place_radius_mm,
        max_tip_distance_mm=g.max_tip_distance_mm,
        cell_mm=g.cell_mm,
    )


def actuator_params(config: SessionConfig) -> ActuatorParams | None:
    """The actuated tip's parameters, if the robot has one (``robot.assist``) and a trial uses it
    (a policy other than ``off``): a robot that never acts leaves the game exactly as without it."""
    section = config.robot.assist
    return None if section is None or not config.assisted else ActuatorParams.from_config(section)


class TrialRunner:
    """The current trial's engine and the latest inputs; used from the main loop only.

    With ``actuator`` (an assisted robot), the game picks and places with the effective tip (the
    hand's tip moved by the actuator, :mod:`game.actuator`), and every tip sample's
    :class:`RobotTip` goes to ``publish_robot``.
    """

    def __init__(
        self,
        params: GameParams,
        publish_event: Callable[[GameEvent], object],
        actuator: ActuatorParams | None = None,
        publish_robot: Callable[[RobotTip], object] | None = None,
    ) -> None:
        self.params = params
        self.actuator = None if actuator is None else Actuator(actuator)
        self._publish_robot = publish_robot
        self.engine: BlockCopyGame | None = None
        self.active = False  # between start_trial and end_trial
        self._publish = publish_event
        self._start_ns = 0
        self._tip: TipPosition | None = None
        self._tip_horizon_ns = -(1 << 62)  # the newest tip sample's t_ns
        self._tip_arrived_s = -math.inf  # when the newest tip sample arrived, monotonic seconds
        self._tips_live = False  # a tip sample arrived within HANDLE_HOLD_S
        self._held: list[HandleEvent] = []  # waiting for a tip sample as new as them
        self._first_wait_s: float | None = None  # when a handle event began waiting for a first tip
        self._predicted: dict[str, str | None] = {}
        self._received: dict[int, int] = {}  # an assistance command's seq: when it arrived

    def start_trial(self, trial: int, seed: int, t_ns: int) -> None:
        engine = BlockCopyGame(self.params, seed=seed, trial=trial)
        self.engine, self.active, self._start_ns = engine, True, t_ns
        self._predicted = {}
        if self.actuator is not None:
            self.actuator.reset()
        self._emit(engine.start(t_ns))
        tip = self._tip
        if tip is not None:
            self._emit(engine.set_tip(tip.x_mm, tip.y_mm, tip.z_mm, t_ns, tip.valid))

    def end_trial(self) -> None:
        self.active = False

    def pause(self, t_ns: int) -> None:
        """The experimenter's pause (:meth:`game.engine.BlockCopyGame.pause`)."""
        if self.active and self.engine is not None:
            self._emit(self.engine.pause(t_ns))

    def resume(self, t_ns: int) -> None:
        if self.active and self.engine is not None:
            self._emit(self.engine.resume(t_ns))

    def feed(self, inputs: Sequence[Input], now_s: float | None = None, now_ns: int | None = None) -> None:
        """Apply ``inputs`` in ``t_ns`` order, publishing the events they cause.

        A handle event waits until a tip sample at least as new as it has arrived, however late
        (a loaded machine or a fast replay can put fusion seconds behind the handle), so a pick or
        place is decided with the tip where it was at the event's time whatever the two streams'
        latencies: the same inputs always give the same events, live and in a replay. It waits
        only while the tip stream is live: once no tip sample has arrived for
        :data:`HANDLE_HOLD_S` of real time (no tip stream, fusion stopped), it is applied with the
        tip last known. Before the session's first tip sample it waits up to that long for the
        stream to start. ``now_s``: the monotonic clock; ``now_ns``: the session clock, recorded
        as the time an assistance command arrived.
        """
        now_s = time.monotonic() if now_s is None else now_s
        for msg in inputs:
            if isinstance(msg, AssistCommand):
                self._received[msg.seq] = msg.t_ns if now_ns is None else now_ns
        for msg in inputs:
            if isinstance(msg, TipPosition):
                self._tip_horizon_ns = max(self._tip_horizon_ns, msg.t_ns)
                self._tip_arrived_s = now_s
        self._tips_live = now_s - self._tip_arrived_s < HANDLE_HOLD_S
        ordered = sorted([*self._held, *inputs], key=lambda m: (m.t_ns, isinstance(m, HandleEvent)))
        hold = self._tips_live or self._starting(ordered, now_s)
        self._held = []
        for msg in ordered:
            if isinstance(msg, HandleEvent) and (self._held or (hold and msg.t_ns > self._tip_horizon_ns)):
                self._held.append(msg)
            else:
                self._apply(msg)

    def _starting(self, pending: Sequence[Input], now_s: float) -> bool:
        """Whether handle events wait for a tip stream that has not started yet: before the first
        tip sample of the session, up to :data:`HANDLE_HOLD_S` after the first event began to wait
        (a fast replay can send the first press before fusion's first tip has arrived)."""
        if self._tip_arrived_s > -math.inf or not any(isinstance(m, HandleEvent) for m in pending):
            self._first_wait_s = None
            return False
        if self._first_wait_s is None:
            self._first_wait_s = now_s
        return now_s - self._first_wait_s < HANDLE_HOLD_S

    def _apply(self, msg: Input) -> None:
        if isinstance(msg, TipPosition):
            self._tip = msg
            if self.active and self.engine is not None:
                x, y = msg.x_mm, msg.y_mm
                if self.actuator is not None:
                    robot = self.actuator.move(msg)
                    x, y = robot.x_mm, robot.y_mm
                    if self._publish_robot is not None:
                        self._publish_robot(robot)
                self._emit(self.engine.set_tip(x, y, msg.z_mm, msg.t_ns, msg.valid))
        elif isinstance(msg, AssistCommand):
            received = self._received.pop(msg.seq, msg.t_ns)
            engine = self.engine
            if self.actuator is not None and self.active and engine is not None and msg.trial == engine.trial:
                self.actuator.command(msg, received)
        elif isinstance(msg, HandleEvent):
            if self.active and self.engine is not None and msg.t_ns >= self._start_ns:
                self._emit(self.engine.handle(msg.kind, msg.t_ns, handle_seq=msg.seq))
        else:
            self._predicted[msg.action] = msg.predicted_id

    def step(self, t_ns: int) -> None:
        """Finish the animations due by ``t_ns``; while the tip stream is live, only those due by
        its newest sample: an animation's end can decide with the tip (a release made while the
        gripper was closing places where the tip is when it has closed), so it must see the tip
        of its own time, not one fusion has not yet delivered."""
        if self.active and self.engine is not None:
            self._emit(self.engine.step(min(t_ns, self._tip_horizon_ns) if self._tips_live else t_ns))

    def state(self, t_ns: int) -> GameState:
        """The game as it looks at ``t_ns``."""
        engine = self.engine
        if engine is None:
            return self._idle_state(t_ns)
        if self.active:
            return engine.state_message(t_ns, highlight_id=self._highlight(engine))
        tip = self._tip
        return msgspec.structs.replace(
            engine.state_message(t_ns),
            running=False,
            tip_x_mm=tip.x_mm if tip is not None and tip.valid else None,
            tip_y_mm=tip.y_mm if tip is not None and tip.valid else None,
        )

    def detail(self) -> str:
        """A few words for the launcher's status view."""
        engine = self.engine
        if engine is None:
            return "idle"
        if not self.active:
            return f"ended trial {engine.trial}"
        if engine.finished:
            return f"trial {engine.trial} complete"
        if engine.paused:
            return f"trial {engine.trial} paused, placed {engine.placed}/{self.params.to_place}"
        return f"trial {engine.trial} placed {engine.placed}/{self.params.to_place}"

    def _highlight(self, engine: BlockCopyGame) -> str | None:
        """The predicted target of the action the participant is about to take."""
        about_to_pick = engine.held is None and engine.gripper == "open"
        return self._predicted.get("pick" if about_to_pick else "place")

    def _idle_state(self, t_ns: int) -> GameState:
        tip = self._tip
        known = tip is not None and tip.valid
        return GameState(
            t_ns=t_ns,
            trial=-1,
            running=False,
            objects=[],
            held=None,
            gripper="open",
            gripper_progress=0.0,
            tip_x_mm=tip.x_mm if known and tip is not None else None,
            tip_y_mm=tip.y_mm if known and tip is not None else None,
            placed=0,
            to_place=self.params.to_place,
        )

    def _emit(self, events: list[GameEvent]) -> None:
        for event in events:
            self._publish(event)
