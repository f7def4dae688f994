"""The live predictor's state: each object's recent gaze distances and the current task context.

:class:`LivePredictor` is pure (no bus): the role feeds it game states and gaze samples in arrival
order, and it returns the prediction for each gaze sample. The features are the offline ones: the
same candidate rules (:class:`~predictor.candidates.BlockCopyRules`), the same rows and fitted
pipeline (:class:`~predictor.online.OnlineScorer`); only the distance history is kept incrementally,
in ring buffers, instead of being read from a recording.
"""

from __future__ import annotations

import time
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
    """Predicts, at every gaze sample, the next pick (gripper empty) or place (piece held)."""

    def __init__(self, scorers: Mapping[str, OnlineScorer], rules: BlockCopyRules | None = None):
        self.scorers = dict(scorers)
        self.rules = rules or BlockCopyRules()
        window = next(iter(self.scorers.values())).params.window
        self.rings = DistanceRings(window)
        self.state: GameState | None = None
        self._trial: int | None = None

    def on_state(self, state: GameState) -> None:
        ids = tuple(o.id for o in state.objects)
        if state.trial != self._trial or ids != self.rings.ids:
            self.rings.reset(ids)
            self._trial = state.trial
        self.state = state

    def on_gaze(self, gaze: ScreenGaze) -> IntentPrediction | None:
        state = self.state
        if state is None or not state.running or not state.objects:
            return None
        t0 = time.perf_counter_ns()
        self.rings.push(gaze_distances(state, self.rings.ids, gaze))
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
        )
