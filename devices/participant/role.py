"""The simulated participant's role: watches the published game and plays it through the devices.

It sees only ``game/state`` (as a person sees the screen) and ``game/events``, and publishes its true
gaze, hand and finger actions as plans (``participant/gaze``, ``participant/tip``,
``participant/handle``) that the simulated device backends sample.
"""

from __future__ import annotations

import queue

from devices.participant.model import Population, SimulatedParticipant, load_population
from runtime import keys
from runtime.messages import GameEvent, GameState, GazeSegment, HandleCommand, TipSegment
from runtime.role import RoleContext


def main(ctx: RoleContext) -> int:
    cfg = ctx.config.roles.participant
    assert cfg is not None
    population: Population = load_population(cfg.profile)
    inbox: queue.SimpleQueue[GameState | GameEvent] = queue.SimpleQueue()
    screen = ctx.config.screen
    participant: SimulatedParticipant | None = None
    trial = -1
    with ctx.open_bus() as bus:
        pubs = {
            GazeSegment: bus.publisher(*keys.PARTICIPANT_GAZE, GazeSegment),
            TipSegment: bus.publisher(*keys.PARTICIPANT_TIP, TipSegment),
            HandleCommand: bus.publisher(*keys.PARTICIPANT_HANDLE, HandleCommand),
        }
        bus.subscribe(ctx.keys.data(*keys.GAME_STATE), GameState, inbox.put)
        bus.subscribe(ctx.keys.data(*keys.GAME_EVENTS), GameEvent, inbox.put)
        params = population.draw_for(cfg.seed)
        bus.set_state("ready")
        while not ctx.stop.is_set():
            try:
                msg = inbox.get(timeout=0.1)
            except queue.Empty:
                continue
            if isinstance(msg, GameEvent):
                if participant is not None:
                    participant.on_event(msg)
                continue
            if msg.trial != trial and msg.running:
                trial = msg.trial
                participant = SimulatedParticipant(
                    params, seed=cfg.seed * 1000 + trial, screen_width_mm=screen.width_mm,
                    screen_height_mm=screen.height_mm,
                )
            if participant is None or not msg.running:
                continue
            for command in participant.update(msg, ctx.clock.now_ns()):
                pubs[type(command)].publish(command)  # type: ignore[attr-defined]
    return 0
