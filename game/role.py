"""The game role: runs the block-copy trials the launcher starts, on the session bus.

Inputs (``fusion/tip``, ``handle/events`` and, with ``game.show_prediction``, ``intent/pick`` and
``intent/place``) are queued by zenoh's thread and applied in the main loop: each batch that has
arrived is fed to the engine in ``t_ns`` order as soon as it is there, so ``pick``, ``place`` and
``mismatch`` go out on ``game/events`` at once. ``game/state`` is published at
``game.state_rate_hz`` in session time; each tick first finishes the gripper animations due by then.

Between trials the state is kept being published with ``running`` false: before the first trial
it has no objects and ``trial`` -1; after a trial it is that trial's last state, frozen, with the
current tip. ``end_trial`` freezes the engine: nothing more is published for that trial, and handle
events stamped before a trial's start are ignored.

With ``game.screenshot`` set, the last frame is written at the end of each trial to the path with
``-trialNN`` inserted before the suffix, and at exit to the path itself (relative to the working
directory).
"""

from __future__ import annotations

import logging
import math
import os
import queue
import time
from collections.abc import Callable

import msgspec
import pygame

from game.display import Display, resolve_display, screenshot_path
from game.engine import BlockCopyGame
from game.errors import GameError
from game.layout import Layout
from game.params import GameParams
from game.pointer import PointerTracker
from game.render import Renderer
from runtime.bus import Bus, Publisher
from runtime.clock import SessionClock, Ticker
from runtime.config import SessionConfig
from runtime.keys import (
    FUSION_TIP,
    GAME_EVENTS,
    GAME_POINTER,
    GAME_STATE,
    HANDLE_EVENTS,
    INTENT_PICK,
    INTENT_PLACE,
)
from runtime.messages import GameEvent, GameState, HandleEvent, IntentPrediction, PointerSample, TipPosition
from runtime.role import RoleContext

log = logging.getLogger(__name__)

Input = TipPosition | HandleEvent | IntentPrediction

#: Longest the main loop waits for input, real seconds: bounds how late it sees controls and stop.
MAX_WAIT_S = 0.05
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


class TrialRunner:
    """The current trial's engine and the latest inputs; used from the main loop only."""

    def __init__(self, params: GameParams, publish_event: Callable[[GameEvent], object]) -> None:
        self.params = params
        self.engine: BlockCopyGame | None = None
        self.active = False  # between start_trial and end_trial
        self._publish = publish_event
        self._start_ns = 0
        self._tip: TipPosition | None = None
        self._tip_horizon_ns = -(1 << 62)  # the newest tip sample's t_ns
        self._tip_arrived_s = -math.inf  # when the newest tip sample arrived, monotonic seconds
        self._tips_live = False  # a tip sample arrived within HANDLE_HOLD_S
        self._held: list[HandleEvent] = []  # waiting for a tip sample as new as them
        self._predicted: dict[str, str | None] = {}

    def start_trial(self, trial: int, seed: int, t_ns: int) -> None:
        engine = BlockCopyGame(self.params, seed=seed, trial=trial)
        self.engine, self.active, self._start_ns = engine, True, t_ns
        self._predicted = {}
        self._emit(engine.start(t_ns))
        tip = self._tip
        if tip is not None:
            self._emit(engine.set_tip(tip.x_mm, tip.y_mm, tip.z_mm, t_ns, tip.valid))

    def end_trial(self) -> None:
        self.active = False

    def feed(self, inputs: list[Input], now_s: float | None = None) -> None:
        """Apply ``inputs`` in ``t_ns`` order, publishing the events they cause.

        A handle event waits until a tip sample at least as new as it has arrived, however late
        (a loaded machine or a fast replay can put fusion seconds behind the handle), so a pick or
        place is decided with the tip where it was at the event's time whatever the two streams'
        latencies: the same inputs always give the same events, live and in a replay. It waits
        only while the tip stream is live: once no tip sample has arrived for
        :data:`HANDLE_HOLD_S` of real time (no tip stream, fusion stopped), it is applied with the
        tip last known. ``now_s``: the monotonic clock.
        """
        now_s = time.monotonic() if now_s is None else now_s
        for msg in inputs:
            if isinstance(msg, TipPosition):
                self._tip_horizon_ns = max(self._tip_horizon_ns, msg.t_ns)
                self._tip_arrived_s = now_s
        self._tips_live = now_s - self._tip_arrived_s < HANDLE_HOLD_S
        ordered = sorted([*self._held, *inputs], key=lambda m: (m.t_ns, isinstance(m, HandleEvent)))
        self._held = []
        for msg in ordered:
            if isinstance(msg, HandleEvent) and (
                self._held or (self._tips_live and msg.t_ns > self._tip_horizon_ns)
            ):
                self._held.append(msg)
            else:
                self._apply(msg)

    def _apply(self, msg: Input) -> None:
        if isinstance(msg, TipPosition):
            self._tip = msg
            if self.active and self.engine is not None:
                self._emit(self.engine.set_tip(msg.x_mm, msg.y_mm, msg.z_mm, msg.t_ns, msg.valid))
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


def subscribe_inputs(
    ctx: RoleContext, bus: Bus, inbox: queue.SimpleQueue[Input], with_predictions: bool
) -> None:
    bus.subscribe(ctx.keys.data(*FUSION_TIP), TipPosition, inbox.put)
    bus.subscribe(ctx.keys.data(*HANDLE_EVENTS), HandleEvent, inbox.put)
    if with_predictions:
        bus.subscribe(ctx.keys.data(*INTENT_PICK), IntentPrediction, inbox.put)
        bus.subscribe(ctx.keys.data(*INTENT_PLACE), IntentPrediction, inbox.put)


def take_inputs(inbox: queue.SimpleQueue[Input], timeout_s: float) -> list[Input]:
    """Everything queued; if nothing is, wait up to ``timeout_s`` for the first item."""
    items: list[Input] = []
    try:
        items.append(inbox.get(timeout=timeout_s) if timeout_s > 0 else inbox.get_nowait())
        while True:
            items.append(inbox.get_nowait())
    except queue.Empty:
        pass
    return items


def seconds_until(clock: SessionClock, t_ns: int) -> float:
    """Real seconds until the session clock reads ``t_ns``, between 0 and :data:`MAX_WAIT_S`."""
    return min(MAX_WAIT_S, max(0.0, (t_ns - clock.now_ns()) / clock.time_scale / 1e9))


class GameRole:
    """The role's main loop, with what it owns."""

    def __init__(
        self, ctx: RoleContext, bus: Bus, display: Display, runner: TrialRunner, states: Publisher[GameState]
    ) -> None:
        self.ctx, self.bus, self.display, self.runner, self.states = ctx, bus, display, runner, states
        self.inbox: queue.SimpleQueue[Input] = queue.SimpleQueue()
        self._detail = "idle"  # main has announced it

    def run(self) -> None:
        ctx, clock = self.ctx, self.ctx.clock
        ticker = Ticker(clock, ctx.config.game.state_rate_hz)
        while not ctx.stop.is_set():
            inputs = take_inputs(self.inbox, seconds_until(clock, ticker.next_ns))
            self.apply_controls()
            self.runner.feed(inputs)
            if clock.now_ns() >= ticker.next_ns:
                t_ns = ticker.wait()
                self.runner.step(t_ns)
                self.display.offer(self.states.publish(self.runner.state(t_ns)))
            if self.display.quit_requested:
                log.info("the game window was closed: stopping")
                ctx.stop.set()
            self.show_detail()
        self.screenshot(None)

    def apply_controls(self) -> None:
        try:
            while True:
                control = self.ctx.controls.get_nowait()
                if control.command == "start_trial":
                    self.runner.start_trial(control.trial, control.seed, self.ctx.clock.now_ns())
                    log.info("trial %d started (seed %d)", control.trial, control.seed)
                elif control.command == "end_trial" and self.runner.active:
                    self.runner.end_trial()
                    self.screenshot(control.trial)
        except queue.Empty:
            pass

    def show_detail(self) -> None:
        detail = self.runner.detail()
        if detail != self._detail:
            self._detail = detail
            self.bus.set_state("ready" if self.runner.engine is None else "running", detail)

    def screenshot(self, trial: int | None) -> None:
        base = self.ctx.config.game.screenshot
        if base is None:
            return
        path = self.display.screenshot(screenshot_path(base, trial))
        if path is not None:
            log.info("wrote %s", path)


def publish_pointer(ctx: RoleContext, bus: Bus, display: Display, renderer: Renderer) -> None:
    """Manual play: the window's pointer, buttons and keys on ``game/pointer`` after each frame
    and on every button or key change (the mouse and keyboard device backends read them)."""
    tracker = PointerTracker((renderer.scale_x, renderer.scale_y))
    pointer = bus.publisher(*GAME_POINTER, PointerSample)

    def on_events(events: list[pygame.event.Event]) -> None:
        for sample in tracker.feed(events, ctx.clock.now_ns()):
            pointer.publish(sample)

    display.on_events = on_events


def main(ctx: RoleContext) -> int:
    cfg = ctx.config
    try:
        params = game_params(cfg)
        mode = resolve_display(cfg.game.display, os.environ)
    except GameError as err:
        log.error("cannot run the game: %s", err)
        return 2
    renderer = Renderer(Layout.from_params(params), (cfg.screen.width_px, cfg.screen.height_px))
    with Display(mode, renderer, cfg.game.fps) as display, ctx.open_bus() as bus:
        events = bus.publisher(*GAME_EVENTS, GameEvent)
        states = bus.publisher(*GAME_STATE, GameState)
        role = GameRole(ctx, bus, display, TrialRunner(params, events.publish), states)
        subscribe_inputs(ctx, bus, role.inbox, cfg.game.show_prediction)
        if mode == "window":
            publish_pointer(ctx, bus, display, renderer)
        bus.set_state("ready", "idle")
        role.run()
        bus.set_state("done", role.runner.detail())
    log.info("stopped after %d frames drawn", display.frames)
    return 0
