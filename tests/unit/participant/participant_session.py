"""A manual-clock session: simulated participants play the real game engine in-process.

The loop stands in for the processes of a live session: the game takes the tip from the tip
track the motion-capture process would rebuild and the handle commands at their ``at_ns``; the
participant sees a game state every ``1 / state_hz`` (or at jittered intervals) and its commands
go into device-side tracks, exactly as the device processes would receive them.
"""

from __future__ import annotations

import heapq
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from devices.participant.model import Population, SimulatedParticipant
from devices.participant.tracks import GazeTrack, TipTrack
from game.engine import BlockCopyGame
from game.params import GameParams
from runtime.messages import GameEvent, GameState, GazeSegment, HandleCommand, TipSegment

MS = 1_000_000
S = 1_000_000_000
LOOKAHEAD_NS = 30 * MS


@dataclass
class TrialRun:
    """Everything one simulated trial produced."""

    person: int
    events: list[GameEvent] = field(default_factory=list)
    gaze: list[GazeSegment] = field(default_factory=list)
    tips: list[TipSegment] = field(default_factory=list)
    handles: list[HandleCommand] = field(default_factory=list)
    states: list[GameState] = field(default_factory=list)
    gaze_track: GazeTrack = field(default_factory=lambda: GazeTrack(keep_ns=1 << 62))
    tip_track: TipTrack = field(default_factory=lambda: TipTrack(keep_ns=1 << 62))
    block_types: dict[str, int] = field(default_factory=dict)  # object id -> block type
    early_violations: int = 0
    end_ns: int = 0
    finished: bool = False


def play_trial(
    participant: SimulatedParticipant,
    game: BlockCopyGame,
    start_ns: int,
    person: int = 0,
    state_gaps_ns: Iterator[int] | None = None,
    tip_hz: float = 120.0,
    max_s: float = 900.0,
    keep_states: bool = False,
    lose: dict[str, int] | None = None,
    state_delay_ns: int = 0,
) -> TrialRun:
    """Play one trial; ``lose`` drops the first N handle commands of a kind (a flaky button);
    ``state_delay_ns``: the participant sees each state that much later (a loaded machine)."""
    run = TrialRun(person)
    seen: deque[GameState] = deque()
    to_lose = dict(lose or {})
    due: list[tuple[int, int, HandleCommand]] = []

    def take(events: list[GameEvent]) -> None:
        for e in events:
            participant.on_event(e)
        run.events.extend(events)

    take(game.start(start_ns))
    t = start_ns
    next_state = start_ns
    dt = round(S / tip_hz)
    while t < start_ns + max_s * S and not game.finished:
        t += dt
        while due and due[0][0] <= t:
            at, _, command = heapq.heappop(due)
            if to_lose.get(command.kind, 0) > 0 and game.running:
                to_lose[command.kind] -= 1
                continue
            x, y, z = run.tip_track.at(at)
            take(game.set_tip(x, y, z, at) + game.handle(command.kind, at, handle_seq=command.seq))
        x, y, z = run.tip_track.at(t)
        take(game.set_tip(x, y, z, t))
        if t < next_state:
            continue
        next_state = t + (next(state_gaps_ns) if state_gaps_ns is not None else round(S / 30))
        state = game.state_message(t)
        if keep_states:
            run.states.append(state)
        if not run.block_types:
            run.block_types = {o.id: o.block_type for o in state.objects}
        seen.append(state)
        while len(seen) > 1 and seen[1].t_ns <= t - state_delay_ns:
            seen.popleft()
        if seen[0].t_ns > t - state_delay_ns:
            continue
        for c in participant.update(seen[0], t):
            start = c.at_ns if isinstance(c, HandleCommand) else c.start_ns
            run.early_violations += start < t + LOOKAHEAD_NS
            if isinstance(c, GazeSegment):
                run.gaze.append(c)
                run.gaze_track.add(c)
            elif isinstance(c, TipSegment):
                run.tips.append(c)
                run.tip_track.add(c)
            else:
                run.handles.append(c)
                heapq.heappush(due, (c.at_ns, len(run.handles), c))
    run.end_ns = t
    run.finished = game.finished
    return run


def play_people(
    n_people: int, trials: int, population_seed: int = 1, population: Population | None = None
) -> list[TrialRun]:
    population = population or Population.named("default")
    params = GameParams()
    runs = []
    for person in range(n_people):
        traits = population.draw(np.random.default_rng([person, population_seed]))
        participant = SimulatedParticipant(traits, person, params.screen_width_mm, params.screen_height_mm)
        t0 = S
        for trial in range(trials):
            game = BlockCopyGame(params, seed=100 * person + trial, trial=trial)
            run = play_trial(participant, game, t0, person)
            runs.append(run)
            t0 = run.end_ns + 5 * S
    return runs
