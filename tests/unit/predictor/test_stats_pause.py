"""The behaviour statistics leave the experimenter's pause out of the pick and place times."""

from __future__ import annotations

import numpy as np

from predictor.stats.measures import Measures, measure_trial
from predictor.stats.reading import TrialData
from runtime.messages import GameEvent

S = 1_000_000_000


def test_a_pause_is_no_part_of_the_action_it_interrupts() -> None:
    timeline = [
        (0, "trial_start", None),
        (4 * S, "pick", "stock/0"),
        (5 * S, "paused", None),
        (65 * S, "resumed", None),
        (67 * S, "place", "cell/3"),
        (70 * S, "trial_complete", None),
    ]
    events = [GameEvent(t_ns=t, seq=i, trial=0, kind=k, object_id=o) for i, (t, k, o) in enumerate(timeline)]  # type: ignore[arg-type]
    t = np.arange(0, 70 * S, S // 10, dtype=np.int64)
    xy = np.full((len(t), 2), 100.0)
    trial = TrialData(
        path="t.mcap",
        participant="P01",
        t_ns=t,
        xy_mm=xy,
        eye_mm=np.full(len(t), 600.0),
        events=events,
        state_t_ns=np.array([0], dtype=np.int64),
        objects={},
    )
    into = Measures()
    measure_trial(trial, into)
    assert into.pick_s == [4.0] and into.place_s == [3.0]  # 1 s before the pause, 2 s after
