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
import os
import time
from typing import Any

import pygame

from game.display import Display, resolve_display, screenshot_path
from game.errors import GameError
from game.layout import Layout
from game.pointer import PointerTracker
from game.render import Renderer
from game.runner import Input, TrialRunner, actuator_params, game_params
from runtime.bus import Bus, Inbox, Publisher
from runtime.clock import SessionClock, Ticker, wake_interval_s
from runtime.keys import (
    ASSIST_COMMAND,
    FUSION_TIP,
    GAME_EVENTS,
    GAME_POINTER,
    GAME_ROBOT,
    GAME_STATE,
    HANDLE_EVENTS,
    INTENT_PICK,
    INTENT_PLACE,
)
from runtime.messages import GameState
from runtime.role import RoleContext
from runtime.streams import Stream

log = logging.getLogger(__name__)

#: Longest the main loop waits for input, real seconds: bounds how late it sees controls and stop.
MAX_WAIT_S = 0.05


def input_streams(with_predictions: bool, assisted: bool = False) -> tuple[Stream[Any], ...]:
    """What the game takes in: the tip and the handle, the predictions it shows and, with an
    actuated tip, the assistance role's commands."""
    return (
        FUSION_TIP,
        HANDLE_EVENTS,
        *((INTENT_PICK, INTENT_PLACE) if with_predictions else ()),
        *((ASSIST_COMMAND,) if assisted else ()),
    )


def seconds_until(clock: SessionClock, t_ns: int) -> float:
    """Real seconds until the session clock reads ``t_ns``, between 0 and :data:`MAX_WAIT_S`."""
    return min(MAX_WAIT_S, max(0.0, (t_ns - clock.now_ns()) / clock.time_scale / 1e9))


class GameRole:
    """The role's main loop, with what it owns."""

    def __init__(
        self, ctx: RoleContext, bus: Bus, display: Display, runner: TrialRunner, states: Publisher[GameState]
    ) -> None:
        self.ctx, self.bus, self.display, self.runner, self.states = ctx, bus, display, runner, states
        assisted = runner.actuator is not None
        self.inbox: Inbox[Input] = bus.inbox(*input_streams(ctx.config.game.show_prediction, assisted))
        self._detail = "idle"  # main has announced it

    def run(self) -> None:
        ctx, clock = self.ctx, self.ctx.clock
        ticker = Ticker(clock, ctx.config.game.state_rate_hz)
        # The states go out as one batch per wake interval (at 20x, 60 Hz is 1,200 states a real
        # second: one zenoh sample each cost the game, the recorder and the participant more
        # than the machine had); each is still computed at its own tick.
        wake_s = wake_interval_s(clock.time_scale)
        pending: list[GameState] = []
        published_s = 0.0
        while not ctx.stop.is_set():
            inputs = self.inbox.take(seconds_until(clock, ticker.next_ns))
            self.apply_controls()
            self.runner.feed(inputs, now_ns=clock.now_ns())
            if clock.now_ns() >= ticker.next_ns:
                t_ns = ticker.wait()
                self.runner.step(t_ns)
                state = self.runner.state(t_ns)
                pending.append(state)
                if state.tip_t_ns is not None:  # how old the hand is that the game shows
                    self.bus.note_behind(clock.now_ns() - state.tip_t_ns)
            if pending and time.monotonic() - published_s >= wake_s:
                self.display.offer(self.states.publish_many(pending)[-1])
                pending, published_s = [], time.monotonic()
            if self.display.quit_requested:
                log.info("the game window was closed: stopping")
                ctx.stop.set()
            self.show_detail()
        if pending:
            self.states.publish_many(pending)
        self.screenshot(None)

    def apply_controls(self) -> None:
        for control in self.ctx.controls.take():
            if control.command == "start_trial":
                self.runner.start_trial(control.trial, control.seed, self.ctx.clock.now_ns())
                log.info("trial %d started (seed %d)", control.trial, control.seed)
            elif control.command == "end_trial" and self.runner.active:
                self.runner.end_trial()
                self.screenshot(control.trial)
            elif control.command == "abandon_trial" and self.runner.active:
                self.runner.end_trial()
                log.info("trial %d abandoned, to be redone", control.trial)
            elif control.command == "pause_trial":
                self.runner.pause(self.ctx.clock.now_ns())
            elif control.command == "resume_trial":
                self.runner.resume(self.ctx.clock.now_ns())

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
    pointer = bus.publisher(GAME_POINTER)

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
        events = bus.publisher(GAME_EVENTS)
        states = bus.publisher(GAME_STATE)
        actuator = actuator_params(cfg)
        robot = bus.publisher(GAME_ROBOT) if actuator is not None else None
        runner = TrialRunner(params, events.publish, actuator, None if robot is None else robot.publish)
        role = GameRole(ctx, bus, display, runner, states)
        if mode == "window":
            publish_pointer(ctx, bus, display, renderer)
        bus.set_state("ready", "idle")
        role.run()
        bus.set_state("done", role.runner.detail())
    log.info("stopped after %d frames drawn", display.frames)
    return 0
