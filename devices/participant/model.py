"""The simulated participant: sees the game's state, plays it through gaze, tip, trigger and rotate.

:class:`SimulatedParticipant` is called at every new :class:`GameState` and returns the commands
it has decided on: gaze and tip segments for the simulated eye tracker and motion capture, and
handle commands for the simulated handle. Every command starts at least ``lookahead_ns`` after the
call, so the device processes have it before it takes effect, and each segment starts where the
previous one left the eye or the tip. Episodes are planned whole (see
:mod:`devices.participant.episodes`) and released a little ahead of time, so a plan can still be
changed: a trigger waits while the tip is not on the piece, rotations wait for the piece to be held,
a release waits for the right orientation, and a pick that failed is released and retried.
"""

from __future__ import annotations

import bisect
import logging
import math
from collections import Counter
from dataclasses import dataclass, field

import msgspec
import numpy as np

from devices.participant.episodes import Command, EpisodePlanner, Gate, Plan, Scene
from devices.participant.population import ParticipantError, ParticipantParams, Population, ProfileError
from devices.participant.tracks import GAZE_REST_MM, TIP_REST_MM, GazeTrack, TipTrack
from runtime.messages import (
    AssistResponse,
    GameEvent,
    GameObject,
    GameState,
    GazeSegment,
    HandleCommand,
    TipSegment,
    Vec2,
    Vec3,
)

#: What :meth:`SimulatedParticipant.update` returns: commands for the devices, and responses.
Output = GazeSegment | TipSegment | HandleCommand | AssistResponse

__all__ = [
    "ParticipantError",
    "ParticipantParams",
    "Population",
    "ProfileError",
    "SimulatedParticipant",
    "load_population",
]

log = logging.getLogger(__name__)

MS = 1_000_000
S = 1_000_000_000
#: How far ahead of its start each kind of command is released (after the lookahead).
_HORIZON_NS = {GazeSegment: 150 * MS, TipSegment: 150 * MS, HandleCommand: 60 * MS}
_MAX_HORIZON_NS = max(_HORIZON_NS.values())
#: Tip-to-centre distance the participant accepts before pulling or releasing the trigger.
_AIM_OK_MM = 28.0
_RETRY_DELAY_NS = 100 * MS
_MAX_DELAYS = 12
#: Commands are published at least this long (session time) before they take effect.
DEFAULT_LOOKAHEAD_NS = 30 * MS
#: Corrections of a robot's pull the participant makes in one episode before treating the tip as
#: lost (the trigger delays and the replanning that follow a tip that will not come onto target).
MAX_ROBOT_CORRECTIONS = 3
#: Session time without a change in the game (a pick, a turn, a placement, a release) after which
#: the plan is given up and made anew from the game state: longer than any episode of the
#: population (see docs/participant-model.md), so a normal episode never reaches it.
STALL_NS = 20 * S
#: ... or this many lookaheads, if longer (at 20x: 60 session s, 3 s of real time).
STALL_LOOKAHEADS = 60
#: A published rotation the game has not confirmed (its ``rotate`` event) holds the release until
#: the game has taken in tip samples this long after the press (at least; 4 lookaheads when
#: longer): on a loaded machine the picture lags the presses, and correcting the orientation it
#: shows would turn the piece past the right one. After it, a press without an event was not taken.
ROTATE_CONFIRM_NS = 2 * S


@dataclass(order=True)
class _Pending:
    start_ns: int
    order: int
    command: Command = field(compare=False)
    gate: Gate = field(compare=False, default="")


def _start_of(c: Command) -> int:
    return c.at_ns if isinstance(c, HandleCommand) else c.start_ns


def _shifted(c: Command, delta_ns: int) -> Command:
    if isinstance(c, HandleCommand):
        return msgspec.structs.replace(c, at_ns=c.at_ns + delta_ns)
    return msgspec.structs.replace(c, start_ns=c.start_ns + delta_ns, end_ns=c.end_ns + delta_ns)


def _seen_ns(state: GameState) -> int:
    """Up to when the game has taken in what the participant did: its state's time, or the time of
    the newest tip it has, if older (a handle event waits for a tip as new as itself)."""
    return state.t_ns if state.tip_t_ns is None else min(state.t_ns, state.tip_t_ns)


def load_population(profile: str) -> Population:
    """The population of a bundled profile name (``default``) or of a YAML file."""
    return Population.named(profile)


class SimulatedParticipant:
    """One simulated person playing the block-copy game.

    ``params``: this person's traits (:meth:`Population.draw`); ``seed``: their episode-to-episode
    randomness; ``eye_position_mm``: where their eyes are (screen mm), used for visual angles.
    """

    def __init__(
        self,
        params: ParticipantParams,
        seed: int,
        screen_width_mm: float,
        screen_height_mm: float,
        eye_position_mm: Vec3 | None = None,
        lookahead_ns: int = DEFAULT_LOOKAHEAD_NS,
        actuated_tip: bool = True,
    ) -> None:
        self.params = params
        self.lookahead_ns = lookahead_ns
        # Without an actuated tip nothing but the machine moves the shown tip from the hand: a
        # shown tip off target while the hand is on it is the devices' picture lagging, waited
        # for (not corrected against, as against a robot's pull).
        self.actuated_tip = actuated_tip
        # A longer lookahead (a higher time scale) means a picture older in session time, so
        # "no progress" is judged over longer too.
        self.stall_ns = max(STALL_NS, STALL_LOOKAHEADS * lookahead_ns)
        # A longer lookahead (a live session at a high time scale) decides earlier, on an older
        # picture of the game: the patience for the tip to arrive grows with it.
        self.max_delays = max(_MAX_DELAYS, math.ceil(4 * lookahead_ns / _RETRY_DELAY_NS))
        self.gaze_rest_mm = GAZE_REST_MM  # the device tracks' defaults, so both start alike
        self.tip_rest_mm = TIP_REST_MM
        eye = eye_position_mm or (screen_width_mm / 2, screen_height_mm / 2 + 50.0, 650.0)
        self._rng = np.random.default_rng(seed)
        self._planner = EpisodePlanner(params, self._rng, eye)
        self.gaze_track = GazeTrack(self.gaze_rest_mm)  # what has been published
        self.tip_track = TipTrack(self.tip_rest_mm)
        self.counters: Counter[str] = Counter()
        self._interrupted = False  # the game was paused since the plan was made
        self._seq: Counter[type] = Counter()
        self._order = 0
        self._pending: list[_Pending] = []
        self._trial: int | None = None
        self._trial_start_ns: dict[int, int] = {}
        self._plan: Plan | None = None
        self._pick_ns: int | None = None
        self._held_seen = False
        self._held_seen_ns = 0
        self._delays = 0
        self._corrections = 0
        self._robot_corrections = 0
        self._responses: list[Output] = []  # made while gating, returned with the commands
        self._response_seq = 0
        self._progress_mark: object = None
        self._progress_ns = 0
        self._stalled_trial: int | None = None
        self._done_until: dict[str, int] = {}  # cells believed complete, until the game shows it
        self._returning_type: int | None = None
        self._unconfirmed_rotates: list[int] = []  # at_ns of rotations not yet seen as events
        # (t_ns, orientation) of the held piece from its newest pick or rotate event
        self._event_orientation: tuple[int, int] | None = None
        self._rotate_confirm_ns = max(ROTATE_CONFIRM_NS, 4 * lookahead_ns)
        self._gaze_end: tuple[int, Vec2] = (0, self.gaze_rest_mm)
        self._tip_end: tuple[int, Vec3] = (0, self.tip_rest_mm)

    # --- public --------------------------------------------------------------------------------

    def on_event(self, event: GameEvent) -> None:
        """A game event as it happens (optional: the game state alone is enough)."""
        if event.kind == "trial_start":
            if event.trial == self._trial and event.trial in self._trial_start_ns:
                self._trial = None  # a trial redone keeps its index: plan it afresh all the same
            self._trial_start_ns[event.trial] = event.t_ns
        elif event.kind == "paused":
            self._interrupted = True
        elif event.kind == "mismatch" and event.object_id is not None:
            self._done_until.pop(event.object_id, None)
        if event.kind == "rotate" and self._unconfirmed_rotates:
            self._unconfirmed_rotates.pop(0)
        if event.kind in ("pick", "rotate") and event.orientation is not None:
            self._event_orientation = (event.t_ns, event.orientation)
        elif event.kind in ("place", "mismatch", "trial_start"):
            self._event_orientation = None

    def update(self, state: GameState, t_ns: int) -> list[Output]:
        """Look at the game as it is at ``t_ns``; return the commands decided on since last time."""
        if not state.running:
            if self._trial is not None and self._pending:
                self._pending.clear()
            self._plan = None
            return []
        if state.trial != self._trial:
            self._start_trial(state, t_ns)
        elif self._interrupted:
            # Back from the experimenter's pause: go on from what the game shows now (let go of a
            # held piece, as a person who put the robot down would have, and pick again).
            self._interrupted = False
            self._replan(state, t_ns, "resumes", release=state.gripper != "open")
        self._supervise(state, t_ns)
        out = self._emit(state, t_ns)
        if self._responses:
            out += self._responses
            self._responses = []
        return out

    # --- planning ------------------------------------------------------------------------------

    def _start_trial(self, state: GameState, t_ns: int) -> None:
        self._trial = state.trial
        self._interrupted = False
        self._progress_ns = _seen_ns(state)
        self._pending.clear()
        self._done_until.clear()
        self._returning_type = None
        start_ns = self._trial_start_ns.get(state.trial, state.t_ns)
        self._restart_from_published(t_ns)
        self._plan_pick(state, start_ns, t_ns + self.lookahead_ns + round(self.params.hand_reaction_s * S))

    def _restart_from_published(self, t_ns: int) -> None:
        """Forget what is pending; continue from where the published segments leave eye and tip."""
        self._pending.clear()
        self._unconfirmed_rotates.clear()
        self._plan = None
        self._pick_ns = None
        earliest = t_ns + self.lookahead_ns + MS
        g = self.gaze_track.last
        g_ns = max(earliest, g.end_ns + 60 * MS if g else 0)
        self._gaze_end = (g_ns, self.gaze_track.at(g_ns))
        tip = self.tip_track.last
        tip_ns = max(earliest, tip.end_ns if tip else 0)
        self._tip_end = (tip_ns, self.tip_track.at(tip_ns))

    def _believed_done(self, t_ns: int) -> set[str]:
        self._done_until = {k: v for k, v in self._done_until.items() if v > t_ns}
        return set(self._done_until)

    def _plan_pick(self, state: GameState, start_ns: int, hand_free_ns: int, retry: bool = False) -> None:
        last = self._plan
        prefer = last.dest.id if last is not None and last.intend_wrong and last.dest is not None else None
        plan = self._planner.pick(
            Scene.from_state(state),
            start_ns,
            hand_free_ns,
            self._gaze_end,
            self._tip_end,
            self._believed_done(state.t_ns),
            self._returning_type,
            prefer,
            retry,
        )
        self._install(plan)
        self._delays = 0
        self._robot_corrections = 0
        if plan is not None:
            self.counters["picks_planned"] += 1

    def _plan_place(self, state: GameState) -> None:
        pick = self._plan
        assert pick is not None
        plan = self._planner.place(
            Scene.from_state(state),
            pick,
            pick.target.orientation,
            self._gaze_end,
            self._tip_end,
            self._believed_done(state.t_ns),
        )
        self._install(plan)
        self._held_seen = False
        self._delays = 0
        self._corrections = 0
        self._robot_corrections = 0

    def _install(self, plan: Plan | None) -> None:
        self._plan = plan
        if plan is None:
            return
        for command, gate in plan.commands:
            self._push(command, gate)
        self._gaze_end = plan.gaze_end
        self._tip_end = plan.tip_end

    def _push(self, command: Command, gate: Gate = "") -> None:
        self._order += 1
        bisect.insort(self._pending, _Pending(_start_of(command), self._order, command, gate))

    def _shift_from(self, index: int, delta_ns: int) -> None:
        for p in self._pending[index:]:
            p.command = _shifted(p.command, delta_ns)
            p.start_ns += delta_ns
        self._gaze_end = (self._gaze_end[0] + delta_ns, self._gaze_end[1])
        self._tip_end = (self._tip_end[0] + delta_ns, self._tip_end[1])

    # --- supervision ---------------------------------------------------------------------------

    def _supervise(self, state: GameState, t_ns: int) -> None:
        """Compare the plan with what the game shows. Every judgement of what the game did is
        made on the time the state shows (``state.t_ns``), never on the time it is looked at: on
        a slow machine the picture arrives late, and a late picture is not a failure."""
        seen_ns = _seen_ns(state)
        self._note_progress(state, seen_ns)
        if state.held is not None and not self._held_seen:
            self._held_seen, self._held_seen_ns = True, state.t_ns
        plan = self._plan
        gripper_ns = round(self.params.gripper_s * S)
        if plan is not None and plan.action == "place":
            shown_by_ns = None if self._pick_ns is None else self._pick_ns + gripper_ns + 600 * MS
            if not self._held_seen and shown_by_ns is not None and seen_ns > shown_by_ns:
                self._replan(state, t_ns, "failed_picks", release=True)
            elif self._held_seen and state.held is None and state.t_ns > self._held_seen_ns:
                # The game shows the gripper empty though nothing was released: the piece is gone.
                self._replan(state, t_ns, "pieces_lost", release=state.gripper != "open")
        elif plan is None and state.held is None and state.gripper == "open" and not self._pending:
            # Nothing planned though the game goes on (a surprise mismatch, a lost piece): pick again.
            self._restart_from_published(t_ns)
            self._plan_pick(state, t_ns, t_ns + self.lookahead_ns)
        if seen_ns - self._progress_ns > self.stall_ns and self._trial is not None:
            if self._stalled_trial != self._trial:
                log.warning(
                    "no progress for %.0f session s in trial %d (placed %d): replanning from the game",
                    (seen_ns - self._progress_ns) / S,
                    self._trial,
                    state.placed,
                )
                self._stalled_trial = self._trial
            self._replan(state, t_ns, "stall_replans", release=state.gripper != "open")

    def _note_progress(self, state: GameState, seen_ns: int) -> None:
        """Progress is a change the game shows: a piece placed, picked, turned or let go."""
        held = state.held
        mark = (state.placed, state.gripper, None if held is None else (held.block_type, held.orientation))
        if mark != self._progress_mark:
            self._progress_mark, self._progress_ns = mark, seen_ns

    def _game_behind(self, state: GameState, at_ns: int) -> bool:
        """The game has not yet seen the tip arrive where it is at ``at_ns`` (the command's time):
        on a loaded machine its picture of the hand is late. Waiting for that costs no patience."""
        settled = self.tip_track.settled_ns(at_ns)
        return state.tip_t_ns is not None and settled is not None and state.tip_t_ns < settled

    def _replan(self, state: GameState, t_ns: int, reason: str, release: bool) -> None:
        """Give up the plan and pick again from what the game shows, letting go first if asked."""
        self.counters[reason] += 1
        log.debug("%s: replanning at %d ns (pick at %s ns)", reason, t_ns, self._pick_ns)
        self._restart_from_published(t_ns)
        self._progress_ns = _seen_ns(state)
        self._held_seen = False
        hand_free = t_ns + self.lookahead_ns
        if release:
            self._push(HandleCommand(t_ns=0, at_ns=t_ns + self.lookahead_ns, kind="trigger_up"))
            hand_free += round(self.params.hand_reaction_s * S)
        self._plan_pick(state, t_ns, hand_free, retry=True)

    # --- emission ------------------------------------------------------------------------------

    def _emit(self, state: GameState, t_ns: int) -> list[Output]:
        out: list[Output] = []
        earliest = t_ns + self.lookahead_ns
        blocked: set[type] = set()
        i = 0
        while i < len(self._pending):
            p = self._pending[i]
            if p.start_ns >= earliest + _MAX_HORIZON_NS:
                break
            kind = type(p.command)
            if kind in blocked or p.start_ns >= earliest + _HORIZON_NS[kind]:
                i += 1
                continue
            if p.start_ns < earliest:  # a late call: the rest of the plan slides
                self.counters["late_ns"] += earliest - p.start_ns
                self._shift_from(i, earliest - p.start_ns)
            verdict = self._gate(p, state, t_ns)
            if verdict == "wait":
                blocked.add(kind)
                i += 1
                continue
            if verdict == "delay":
                self._shift_from(i, _RETRY_DELAY_NS)
                continue
            if verdict == "abort":
                return out
            del self._pending[i]
            out.append(self._publish(p.command, t_ns))
            self._after_publish(p, state, t_ns)
        return out

    def _publish(self, command: Command, t_ns: int) -> GazeSegment | TipSegment | HandleCommand:
        kind = type(command)
        seq = self._seq[kind]
        self._seq[kind] += 1
        message = msgspec.structs.replace(command, t_ns=t_ns, seq=seq)
        if isinstance(message, GazeSegment):
            self.gaze_track.add(message)
        elif isinstance(message, TipSegment):
            self.tip_track.add(message)
        else:
            self.counters[message.kind] += 1
            if message.kind == "rotate":
                self._unconfirmed_rotates.append(message.at_ns)
        return message

    def _after_publish(self, p: _Pending, state: GameState, t_ns: int) -> None:
        plan = self._plan
        if p.gate == "pick" and plan is not None:
            assert isinstance(p.command, HandleCommand)
            self._pick_ns = p.command.at_ns
            self._returning_type = None
            self._plan_place(state)
            if self._plan is None:  # nothing left to place it on: let go
                let_go_ns = t_ns + self.lookahead_ns + 200 * MS
                self._push(HandleCommand(t_ns=0, at_ns=let_go_ns, kind="trigger_up"))
        elif p.gate == "release" and plan is not None:
            assert isinstance(p.command, HandleCommand)
            release_ns = p.command.at_ns
            gripper_ns = round(self.params.gripper_s * S)
            if plan.intend_wrong:
                self._returning_type = plan.target.block_type
            else:
                self._done_until[plan.target.id] = release_ns + gripper_ns + 500 * MS
            hand_free = release_ns + gripper_ns + round(self.params.hand_reaction_s * S)
            self._plan_pick(state, release_ns, hand_free)

    def _gate(self, p: _Pending, state: GameState, t_ns: int) -> str:
        """``go``, ``wait`` (not yet, no harm), ``delay`` (slide the plan) or ``abort`` (replanned)."""
        if p.gate == "pick":
            return self._gate_pick(p, state, t_ns)
        if p.gate == "held":
            if state.held is not None or self._held_seen:
                return "go"
            if p.start_ns >= t_ns + self.lookahead_ns + 40 * MS:
                return "wait"
            return "delay"
        if p.gate == "release":
            return self._gate_release(p, state, t_ns)
        return "go"

    def _tip_error_mm(self, state: GameState, target_id: str, at_ns: int) -> float:
        target = Scene.from_state(state).by_id.get(target_id)
        if target is None:
            return math.inf
        if state.tip_x_mm is not None and state.tip_y_mm is not None:
            x, y = state.tip_x_mm, state.tip_y_mm
        else:
            x, y, _ = self.tip_track.at(at_ns)
        return math.dist((x, y), (target.x_mm, target.y_mm))

    def _gate_pick(self, p: _Pending, state: GameState, t_ns: int) -> str:
        plan = self._plan
        if plan is None:
            return "abort"
        piece = Scene.from_state(state).by_id.get(plan.target.id)
        ready = (
            piece is not None
            and piece.present
            and state.gripper == "open"
            and self._tip_error_mm(state, plan.target.id, p.start_ns) <= _AIM_OK_MM
        )
        if ready:
            # The piece in the slot may be a fresh one since the plan: use what is there now.
            assert piece is not None
            plan.target = piece
            return "go"
        if self._game_behind(state, p.start_ns) or self._devices_behind(state, plan.target.id):
            return "delay"
        if self._resist_robot(p, state, plan.target.id, t_ns):
            return "wait"
        self._delays += 1
        self.counters["trigger_delays"] += 1
        if self._delays <= self.max_delays:
            return "delay"
        self._restart_from_published(t_ns)
        self._plan_pick(state, t_ns, t_ns + self.lookahead_ns, retry=True)
        return "abort"

    def _shown_off_hand(self, state: GameState, target_id: str) -> tuple[Vec2, GameObject] | None:
        """(shown tip, target object) when the hand was on the target at the time of the game's newest tip
        sample but that sample is not; None otherwise. Without an actuated tip that is the motion
        capture lagging the hand; with one, the robot's pull."""
        target = Scene.from_state(state).by_id.get(target_id)
        if target is None or state.tip_x_mm is None or state.tip_y_mm is None:
            return None
        hand_then = self.tip_track.at(state.tip_t_ns if state.tip_t_ns is not None else state.t_ns)
        shown = (state.tip_x_mm, state.tip_y_mm)
        goal = (target.x_mm, target.y_mm)
        if math.dist(hand_then[:2], goal) > _AIM_OK_MM or math.dist(shown, goal) <= _AIM_OK_MM:
            return None  # the hand is off itself (an ordinary delay), or the tip is on target
        return shown, target

    def _devices_behind(self, state: GameState, target_id: str) -> bool:
        """Without an actuated tip, the shown tip lags the hand (:meth:`_shown_off_hand`): its
        command came late on a loaded machine; waiting for it costs no patience."""
        if self.actuated_tip or self._shown_off_hand(state, target_id) is None:
            return False
        self.counters["devices_behind_delays"] += 1
        return True

    def _resist_robot(self, p: _Pending, state: GameState, target_id: str, t_ns: int) -> bool:
        """The hand is on the target but the tip the game shows is not: an actuated tip has pulled
        it away. Correct against the pull as a person does with visual feedback: after a reaction
        time, a corrective movement of the hand by the error seen (target minus shown tip), timed
        by the same Fitts' law as any reach; the trigger waits for it. True if a correction was
        made (the pending action then waits for it)."""
        if not self.actuated_tip or self._robot_corrections >= MAX_ROBOT_CORRECTIONS:
            return False
        last = self.tip_track.last
        if last is None or any(isinstance(q.command, TipSegment) for q in self._pending):
            return False  # a movement is still to come: nothing to correct yet
        off = self._shown_off_hand(state, target_id)
        if off is None:
            return False
        shown, target = off
        goal = (target.x_mm, target.y_mm)
        start = max(last.end_ns, t_ns + self.lookahead_ns + round(self.params.hand_reaction_s * S))
        here = self.tip_track.at(start)
        to = (here[0] + goal[0] - shown[0], here[1] + goal[1] - shown[1], here[2])
        duration = self._planner.reach_ns(here, to, target.size_mm)
        act = start + duration + round(self.params.arrive_lead_min_s * S)
        self._shift_from(self._pending.index(p), max(0, act - p.start_ns))  # the action waits for it
        self._push(
            TipSegment(
                t_ns=0, start_ns=start, end_ns=start + duration, from_mm=here, to_mm=to, target_id=target_id
            )
        )
        self._tip_end = (start + duration, to)
        self._responses.append(
            AssistResponse(
                t_ns=t_ns,
                seq=self._response_seq,
                trial=state.trial,
                kind="correction",
                target_id=target_id,
                error_mm=math.dist(shown, goal),
                start_ns=start,
                end_ns=start + duration,
            )
        )
        self._response_seq += 1
        self._robot_corrections += 1
        self.counters["robot_corrections"] += 1
        return True

    def _gate_release(self, p: _Pending, state: GameState, t_ns: int) -> str:
        plan = self._plan
        held = state.held
        if plan is None or held is None:
            return "go" if held is not None else "wait"
        if self._unconfirmed_rotates:
            # The game takes a handle event in once its tip is as new: its newest tip sample, not
            # the picture's time, is how far it has got.
            got_to = state.tip_t_ns if state.tip_t_ns is not None else state.t_ns
            if got_to < self._unconfirmed_rotates[-1] + self._rotate_confirm_ns:
                self.counters["rotate_confirm_delays"] += 1
                return "delay"  # the game has not shown the turns yet: no patience lost
            self._unconfirmed_rotates.clear()
        # The game's events say how the piece is turned as soon as it turns; the picture may
        # still show it before its last turns on a loaded machine.
        orientation = held.orientation if self._event_orientation is None else self._event_orientation[1]
        if orientation != plan.expected_orientation and self._corrections < 3:
            self._corrections += 1
            self.counters["rotate_corrections"] += 1
            presses = (plan.expected_orientation - orientation) % 4
            first = t_ns + self.lookahead_ns + 100 * MS
            release = first + presses * 400 * MS + 200 * MS
            self._shift_from(self._pending.index(p), max(0, release - p.start_ns))
            for k in range(presses):
                self._push(HandleCommand(t_ns=0, at_ns=first + k * 400 * MS, kind="rotate"))
            return "wait"
        off_target = self._tip_error_mm(state, plan.target.id, p.start_ns) > _AIM_OK_MM
        behind = self._game_behind(state, p.start_ns) or self._devices_behind(state, plan.target.id)
        if off_target and behind:
            return "delay"
        if off_target and self._resist_robot(p, state, plan.target.id, t_ns):
            return "wait"
        if off_target and self._delays < self.max_delays:
            self._delays += 1
            self.counters["trigger_delays"] += 1
            return "delay"
        return "go"
