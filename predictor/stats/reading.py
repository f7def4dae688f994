"""Reading a recording's gaze, game states and events for the statistics."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from predictor.errors import DatasetError
from predictor.series import FloatArray, hold_rows
from runtime.keys import FUSION_GAZE, GAME_EVENTS, GAME_STATE
from runtime.messages import GameEvent
from runtime.recording import TrialRecording

GAZE_STREAM = FUSION_GAZE.suffix
STATE_STREAM = GAME_STATE.suffix
EVENTS_STREAM = GAME_EVENTS.suffix


@dataclass
class TrialData:
    """One trial's gaze samples (NaN where invalid), events and object positions over time."""

    path: str
    participant: str
    t_ns: NDArray[np.int64]
    xy_mm: FloatArray
    eye_mm: FloatArray
    events: list[GameEvent]
    state_t_ns: NDArray[np.int64]
    objects: dict[str, tuple[FloatArray, float]]  # id -> (positions per state (n, 2), size)


def load_trial_data(path: Path) -> TrialData:
    """The streams of one recording that the statistics need."""
    trial = TrialRecording.open(path, (FUSION_GAZE, GAME_STATE, GAME_EVENTS))
    participant = trial.metadata.participant
    gaze, states, events = trial.of(FUSION_GAZE), trial.of(GAME_STATE), trial.of(GAME_EVENTS)
    if not gaze or not states or not events:
        raise DatasetError(
            f"{path}: needs gaze, game state and game events (got {len(gaze)}, {len(states)}, {len(events)})"
        )
    t = np.array([g.t_ns for g in gaze], dtype=np.int64)
    xy = np.array(
        [(g.x_mm, g.y_mm) if g.valid and g.x_mm is not None else (math.nan, math.nan) for g in gaze]
    )
    eye = np.array([g.eye_distance_mm if g.eye_distance_mm is not None else math.nan for g in gaze])
    ids = list(dict.fromkeys(o.id for s in states for o in s.objects))
    col = {oid: j for j, oid in enumerate(ids)}
    pos = np.full((len(states), len(ids), 2), math.nan)
    sizes = dict.fromkeys(ids, 0.0)
    for i, s in enumerate(states):
        for o in s.objects:
            pos[i, col[o.id]] = (o.x_mm, o.y_mm)
            sizes[o.id] = o.size_mm
    objects: dict[str, tuple[FloatArray, float]] = {}
    for oid, j in col.items():
        objects[oid] = (hold_rows(pos[:, j]), sizes[oid])
    state_t = np.array([s.t_ns for s in states], dtype=np.int64)
    return TrialData(str(path), participant, t, xy, eye, events, state_t, objects)
