"""The simulated participant's role: watches the published game and plays it through the devices.

It sees only ``game/state`` (as a person sees the screen) and ``game/events``, and publishes its true
gaze, hand and finger actions as plans (``participant/gaze``, ``participant/tip``,
``participant/handle``) that the simulated device backends sample; with an actuated tip, also how it
responded to the robot (``participant/response``).
"""

from __future__ import annotations

from typing import Any

from devices.participant.model import DEFAULT_LOOKAHEAD_NS, Population, SimulatedParticipant, load_population
from runtime import keys
from runtime.bus import Inbox, Publisher
from runtime.messages import AssistResponse, GameEvent, GameState, GazeSegment, HandleCommand, TipSegment
from runtime.role import RoleContext

Publishers = dict[type, Publisher[Any]]


def publish(pubs: Publishers, command: GazeSegment | TipSegment | HandleCommand | AssistResponse) -> None:
    pub = pubs.get(type(command))
    if pub is not None:  # a response is published in assisted sessions only
        pub.publish(command)


#: How long (real time) before it takes effect a command is published, at the least: long enough
#: to reach the device processes on a loaded machine. In session time it grows with the scale.
REAL_LEAD_S = 0.05


def lookahead_ns(time_scale: float) -> int:
    """The participant's lookahead in session time: the model's default, or ``REAL_LEAD_S`` of
    real time if that is longer (at 20x the default 30 ms of session time is 1.5 ms of real time,
    and a command a loaded machine delivers late fires after the tip has moved on)."""
    return max(DEFAULT_LOOKAHEAD_NS, round(REAL_LEAD_S * 1e9 * time_scale))


def main(ctx: RoleContext) -> int:
    cfg = ctx.config.roles.participant
    assert cfg is not None
    population: Population = load_population(cfg.profile)
    participant = SimulatedParticipant(
        population.draw_for(cfg.seed),
        seed=cfg.seed,
        screen_width_mm=ctx.config.screen.width_mm,
        screen_height_mm=ctx.config.screen.height_mm,
        eye_position_mm=cfg.eye_position_mm,
        lookahead_ns=lookahead_ns(ctx.config.session.time_scale),
        actuated_tip=ctx.config.robot.assist is not None,
    )
    with ctx.open_bus() as bus:
        pubs: Publishers = {
            GazeSegment: bus.publisher(keys.PARTICIPANT_GAZE),
            TipSegment: bus.publisher(keys.PARTICIPANT_TIP),
            HandleCommand: bus.publisher(keys.PARTICIPANT_HANDLE),
        }
        if ctx.config.robot.assist is not None:
            pubs[AssistResponse] = bus.publisher(keys.PARTICIPANT_RESPONSE)
        inbox: Inbox[GameState | GameEvent] = bus.inbox(keys.GAME_STATE, keys.GAME_EVENTS)
        bus.set_state("ready")
        while not ctx.stop.is_set():
            state = newest_state(inbox, participant)
            if state is not None:
                bus.note_behind(ctx.clock.now_ns() - state.t_ns)  # how old the picture looked at is
            if state is not None and state.running:
                for command in participant.update(state, ctx.clock.now_ns()):
                    publish(pubs, command)
            bus.set_counts(participant.counters)
    return 0


def newest_state(inbox: Inbox[GameState | GameEvent], participant: SimulatedParticipant) -> GameState | None:
    """Wait up to 0.1 s for news; hand every event over in order and return only the newest state.

    A person looks at the screen as it is now, not at every frame they missed: on a slow machine
    the states queue up faster than they are looked at, and taking them one by one would leave
    the participant acting on an ever older picture of the game.
    """
    batch = inbox.take(timeout_s=0.1)
    state = None
    for msg in batch:
        if isinstance(msg, GameEvent):
            participant.on_event(msg)
        else:
            state = msg
    return state
