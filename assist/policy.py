"""What the robot does with a prediction: the assistance policies.

The predictor publishes, at every gaze sample, the probability of each valid candidate (the pieces
the person can pick, or the cells the held piece can go to). A policy turns these into commands
for the robot's actuated tip (:class:`~runtime.messages.AssistCommand`):

- ``off``: no command; the tip stays where the hand holds it (a session without assistance).
- ``obey``: once the same candidate has been the most probable, at or above ``threshold``, for
  ``dwell_s`` of session time, go for it.
- ``rebel``: on the same schedule, go for the most probable *other* valid candidate.
- ``random``: on the same schedule, go for a valid candidate drawn at random (the control: a robot
  that acts as often as the obedient one, knowing nothing).

A command holds until the person acts (the pick or place changes the action), the prediction
settles on another candidate, or the trial ends: then the robot is sent back to neutral. Every
command says why (the candidate predicted, its probability, the target's own).
"""

from __future__ import annotations

import random
from collections.abc import Callable

from runtime.config import AssistSection, SessionConfig
from runtime.messages import AssistCommand, GameState, IntentPrediction

S = 1_000_000_000


class AssistPolicy:
    """One session's policy, fed game states and predictions in arrival order (no I/O)."""

    def __init__(self, config: SessionConfig, condition: Callable[[int], str] | None = None) -> None:
        section = config.robot.assist or AssistSection()
        self.section = section
        self._condition = condition or config.condition
        self._dwell_ns = round(section.dwell_s * S)
        self._rng = random.Random(section.seed)
        self._state: GameState | None = None
        self._streak: tuple[str, str] | None = None  # (action, candidate) predicted confidently
        self._streak_ns = 0
        self._acted_on: tuple[str, str] | None = None  # the streak the standing command came from
        self._standing: AssistCommand | None = None  # the last command, if not neutral
        self.counts: dict[str, int] = {}

    def _count(self, what: str) -> None:
        self.counts[what] = self.counts.get(what, 0) + 1

    @staticmethod
    def action_of(state: GameState) -> str:
        return "pick" if state.held is None else "place"

    def on_state(self, state: GameState) -> AssistCommand | None:
        """A new game state; the neutral command it calls for (the person acted, the trial ended)."""
        last = self._state
        self._state = state
        standing = self._standing
        if standing is None:
            return None
        if not state.running or state.trial != standing.trial:
            return self._neutral(state, standing, "trial_end")
        if self.action_of(state) != standing.action or (last is not None and last.placed != state.placed):
            return self._neutral(state, standing, "acted")
        target = next((o for o in state.objects if o.id == standing.target_id), None)
        if target is None or (target.kind == "stock" and not target.present) or target.complete:
            return self._neutral(state, standing, "target_gone")
        return None

    def _neutral(self, state: GameState, standing: AssistCommand, reason: str) -> AssistCommand:
        self._standing, self._acted_on, self._streak = None, None, None
        self._count(f"neutral_{reason}")
        return AssistCommand(
            t_ns=state.t_ns,
            trial=standing.trial,
            action=None,
            policy=standing.policy,
            target_id=None,
            reason=reason,
        )

    def on_prediction(self, prediction: IntentPrediction) -> AssistCommand | None:
        """A new prediction; the command it calls for, if any."""
        state = self._state
        if state is None or not state.running:
            return None
        policy = self._condition(state.trial)
        if policy == "off" or prediction.action != self.action_of(state):
            return None  # no assistance, or a prediction made before the person's last action
        top = prediction.predicted_id
        probabilities = {c.id: c.probability for c in prediction.candidates}
        p_top = probabilities.get(top, 0.0) if top is not None else 0.0
        if top is None or p_top < self.section.threshold:
            self._streak = None
            return None
        streak = (prediction.action, top)
        if streak != self._streak:
            self._streak, self._streak_ns = streak, prediction.t_ns
        if prediction.t_ns - self._streak_ns < self._dwell_ns or streak == self._acted_on:
            return None
        target = self._choose(policy, top, probabilities)
        self._acted_on = streak
        if target is None:
            self._count("no_other_candidate")
            return None
        obj = next((o for o in state.objects if o.id == target), None)
        if obj is None:
            self._count("target_not_in_state")
            return None
        self._count(f"acted_{policy}")
        command = AssistCommand(
            t_ns=prediction.t_ns,
            trial=state.trial,
            action=prediction.action,
            policy=policy,  # type: ignore[arg-type]
            target_id=target,
            target_x_mm=obj.x_mm,
            target_y_mm=obj.y_mm,
            predicted_id=top,
            probability=p_top,
            target_probability=probabilities.get(target, 0.0),
            gaze_t_ns=prediction.t_ns,
            reason="confident",
        )
        self._standing = command
        return command

    def _choose(self, policy: str, top: str, probabilities: dict[str, float]) -> str | None:
        if policy == "obey":
            return top
        others = sorted((k for k in probabilities if k != top), key=lambda k: (-probabilities[k], k))
        if policy == "rebel":
            return others[0] if others else None
        return self._rng.choice(sorted(probabilities))  # random: any valid candidate, the top one too
