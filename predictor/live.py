"""The live predictor's state: each object's recent gaze distances and the current task context.

:class:`LivePredictor` is pure (no bus): the role feeds it game states and gaze samples in arrival
order, and it returns the prediction for each gaze sample. The features are the offline ones: the
same candidate rules (:class:`~predictor.candidates.BlockCopyRules`), the same rows and fitted
pipeline (:class:`~predictor.online.OnlineScorer`); only the distance history is kept incrementally,
in ring buffers, instead of being read from a recording.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from predictor.candidates import BlockCopyRules
from predictor.online import OnlineScorer
from predictor.series import FloatArray
from runtime.messages import Candidate, GameState, IntentPrediction, ScreenGaze


@dataclass
class DistanceRings:
    """The newest ``window`` gaze distances (mm) to every object, oldest first; NaN in gaps."""

    window: int
    ids: tuple[str, ...] = ()
    _buf: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    _next: int = 0

    def reset(self, ids: tuple[str, ...]) -> None:
        self.ids = ids
        self._buf = np.full((len(ids), self.window), np.nan)
        self._next = 0

    def push(self, distances: FloatArray) -> None:
        self._buf[:, self._next] = distances
        self._next = (self._next + 1) % self.window

    def windows(self) -> dict[str, FloatArray]:
        ordered = np.roll(self._buf, -self._next, axis=1)
        return {oid: ordered[i] for i, oid in enumerate(self.ids)}


def gaze_distances(state: GameState, ids: tuple[str, ...], gaze: ScreenGaze) -> FloatArray:
    """Distance (mm) from the gaze point to each object's centre; NaN when the gaze is invalid."""
    if not gaze.valid or gaze.x_mm is None or gaze.y_mm is None:
        return np.full(len(ids), np.nan)
    pos = {o.id: (o.x_mm, o.y_mm) for o in state.objects}
    xy = np.array([pos.get(i, (np.nan, np.nan)) for i in ids])
    return np.hypot(xy[:, 0] - gaze.x_mm, xy[:, 1] - gaze.y_mm)


class LivePredictor:
    """Predicts, at every gaze sample, the next pick (gripper empty) or place (piece held).

    Each gaze sample is paired with the newest game state taken at or before it (by ``t_ns``), as
    the offline pipeline does, so a late gaze stream does not see a newer context than it should.
    """

    #: Game states kept to pair late gaze samples with (seconds of session time).
    STATE_HISTORY_NS = 2_000_000_000

    def __init__(self, scorers: Mapping[str, OnlineScorer], rules: BlockCopyRules | None = None):
        self.scorers = dict(scorers)
        self.rules = rules or BlockCopyRules()
        params = next(iter(self.scorers.values())).params
        window = params.window
        self.rings = DistanceRings(window)
        #: the gaze's nominal period (session time): a longer silence is a gap of lost samples
        self.period_ns = 1e9 / params.rate_hz
        self._last_gaze_ns: int | None = None
        self.states: deque[GameState] = deque()
        self._trial: int | None = None
        self._rings_key: tuple[int, tuple[str, ...]] | None = None
        # Gaze samples that came before the trial's objects did, each with the state it came in
        # (or, if none had come, the first to come after it): the recording keeps them. When the
        # objects come, each is paired again, as the offline grid pairs it: with the newest state
        # at or before it, now that more are in; else with that state (without objects: no
        # distance; the first state, for a sample before every state).
        self._early: deque[list[Any]] = deque(maxlen=window)

    @property
    def state(self) -> GameState | None:
        return self.states[-1] if self.states else None

    def on_state(self, state: GameState) -> None:
        if state.trial != self._trial:
            self.states.clear()
            self._trial = state.trial
        self.states.append(state)
        for early in self._early:
            if early[1] is None:
                early[1] = state
        while self.states and state.t_ns - self.states[0].t_ns > self.STATE_HISTORY_NS:
            self.states.popleft()

    def state_at(self, t_ns: int) -> GameState | None:
        """The newest state at or before ``t_ns`` (the oldest kept if all are newer)."""
        for state in reversed(self.states):
            if state.t_ns <= t_ns:
                return state
        return self.states[0] if self.states else None

    def _push(self, state: GameState, ids: tuple[str, ...], gaze: ScreenGaze) -> None:
        """One sample into the history. Samples lost before it (a silence of more than 1.5
        periods) enter as gaps, one per period, so that the window stays ``window_s`` long: the
        offline grid has a NaN point wherever no sample is within half a period."""
        if self._last_gaze_ns is not None:
            silence = gaze.t_ns - self._last_gaze_ns
            if silence > 1.5 * self.period_ns:
                lost = min(round(silence / self.period_ns) - 1, self.rings.window)
                for _ in range(lost):
                    self.rings.push(np.full(len(ids), np.nan))
        self._last_gaze_ns = gaze.t_ns
        self.rings.push(gaze_distances(state, ids, gaze))

    def on_gaze(self, gaze: ScreenGaze, predict: bool = True) -> IntentPrediction | None:
        """Take in one gaze sample; return the prediction for it (unless ``predict`` is false: a
        backlogged role still feeds every sample into the history but predicts only the newest)."""
        state = self.state_at(gaze.t_ns)
        if state is None or not state.objects:
            self._early.append([gaze, state])
            return None
        t0, cpu0 = time.perf_counter_ns(), time.thread_time_ns()
        ids = tuple(o.id for o in state.objects)
        if (state.trial, ids) != self._rings_key:
            # a new trial (or layout) starts an empty history, as its recording starts one
            self._rings_key = (state.trial, ids)
            self.rings.reset(ids)
            self._last_gaze_ns = None
            for early, came_in in self._early:
                paired = self.state_at(early.t_ns) or state
                if paired.t_ns > early.t_ns and came_in is not None:
                    paired = came_in
                self._push(paired, ids, early)
            self._early.clear()
        # every sample of the trial enters the history, also before the game runs (as the
        # recording has them); predictions are made only while it runs
        self._push(state, ids, gaze)
        if not predict or not state.running:
            return None
        action = "pick" if state.held is None else "place"
        context: Any = (
            self.rules.pick(state) if state.held is None else self.rules.place(state, state.held.block_type)
        )
        scorer = self.scorers[action]
        probabilities = scorer.probabilities(context, self.rings.windows())
        predicted = max(probabilities, key=probabilities.__getitem__) if probabilities else None
        return IntentPrediction(
            t_ns=gaze.t_ns,
            action=action,  # type: ignore[arg-type]
            candidates=[Candidate(id=k, probability=v) for k, v in probabilities.items()],
            predicted_id=predicted,
            compute_ns=time.perf_counter_ns() - t0,
            model=scorer.model,
            state_t_ns=state.t_ns,
            cpu_ns=time.thread_time_ns() - cpu0,
        )
