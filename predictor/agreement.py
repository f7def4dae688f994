"""Do the online predictions stored in a recording agree with the offline pipeline's?

For every ``intent/*`` message of a recording, the offline path rebuilds the same window from the
recording (:func:`predictor.dataset.load_trial`: the gaze on the uniform grid, distances to every
object) and the same context (the game state the prediction says it was made in, ``state_t_ns``;
for recordings without it, the newest state at or before the gaze sample), scores it with the same
saved model, and compares the predicted object.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from predictor.candidates import BlockCopyRules
from predictor.dataset import load_trial
from predictor.online import OnlineScorer
from predictor.persist import load_models
from runtime.messages import GameState, IntentPrediction
from runtime.recording import read_messages


@dataclass(frozen=True)
class Agreement:
    samples: int
    agree: int
    same_action: int

    @property
    def fraction(self) -> float:
        return self.agree / self.samples if self.samples else float("nan")


def offline_agreement(recording: Path, model_dir: Path, model: str | None = None) -> Agreement:
    """``model``: the saved model to score with; by default the one the intents name (the live
    scorer), ``svm`` for a recording whose intents name none."""
    models, params, _ = load_models(model_dir)
    intents = [r.message for r in read_messages(recording) if isinstance(r.message, IntentPrediction)]
    if model is None:
        named = {i.model for i in intents if i.model}
        if len(named) > 1:
            raise ValueError(f"{recording}: the intents name several models {sorted(named)}; pass model=")
        model = named.pop() if named else "svm"
    scorers = {a: OnlineScorer.from_models(models, params, a, model) for a in ("pick", "place")}
    series, streams = load_trial(recording, params.rate_hz)
    states: list[GameState] = streams.states
    state_t = np.array([s.t_ns for s in states], dtype=np.int64)
    rules, w = BlockCopyRules(), params.window
    padded = np.vstack([np.full((w, series.distances_mm.shape[1]), np.nan), series.distances_mm])
    agree = same_action = 0
    for intent in intents:
        context_ns = intent.t_ns if intent.state_t_ns is None else intent.state_t_ns
        state = states[max(int(np.searchsorted(state_t, context_ns, side="right")) - 1, 0)]
        if not state.running:
            continue
        action = "pick" if state.held is None else "place"
        if action != intent.action:
            continue
        same_action += 1
        # the window ends at the prediction's own gaze sample (in the padded array)
        end = series.nearest_index(intent.t_ns) + w
        windows = {oid: padded[end - w + 1 : end + 1, series.columns[oid]] for oid in series.object_ids}
        context = rules.pick(state) if state.held is None else rules.place(state, state.held.block_type)
        probabilities = scorers[action].probabilities(context, windows)
        predicted = max(probabilities, key=probabilities.__getitem__) if probabilities else None
        agree += predicted == intent.predicted_id
    return Agreement(len(intents), agree, same_action)
