"""The live predictor sees the same windows as the offline pipeline reads from the recording.

A session's recording starts before the game runs: gaze before any game state, states without
objects (the game starting), states with objects before the trial runs; the game's states reach
the predictor late; and the gaze clock's samples need not fall on the offline grid's whole
nanoseconds. Through all of it, the predictions made live at every gaze sample are the offline
ones, sample for sample.
"""

from __future__ import annotations

from pathlib import Path

import msgspec
import numpy as np
import pytest

from predictor.agreement import offline_agreement
from predictor.dataset import load_trial
from predictor.role import load_live_predictor
from runtime.keys import FUSION_GAZE, GAME_EVENTS, GAME_STATE, INTENT_PICK, INTENT_PLACE, SessionKeys
from runtime.messages import GameEvent, GameState, IntentPrediction, ScreenGaze
from runtime.recording import SESSION_METADATA, RecordingWriter, read_messages
from runtime.recording.metadata import read_metadata

NS = 1_000_000_000
GAZE_NS = NS // 75
STATE_NS = NS // 60
#: How late (session time) the game's states reach the predictor.
STATE_LAG_NS = 25_000_000


def _steady(gaze: list[ScreenGaze], start: float) -> list[ScreenGaze]:
    lost = {700, 1500, 1501, 1502, 2600, *range(3000, 3020)}
    return [
        msgspec.structs.replace(g, t_ns=round(start + k * NS / 75), seq=k)
        for k, g in enumerate(gaze)
        if k not in lost
    ]


def _session_like(trial: Path, out: Path, model: str, model_dir: Path) -> list[IntentPrediction]:
    """``trial`` as a live session records it: a start before the game runs (gaze first, then the
    game's states without objects, then with objects but not running), the states arriving
    ``STATE_LAG_NS`` late. The predictor is fed in arrival order; its intents are written beside."""
    msgs = [r.message for r in read_messages(trial)]
    gaze = [m for m in msgs if isinstance(m, ScreenGaze)]
    states = [m for m in msgs if isinstance(m, GameState)]
    t0 = min(gaze[0].t_ns, states[0].t_ns)
    # the game starts: no objects yet, under the launcher's trial number -1
    early_states = [
        msgspec.structs.replace(states[0], t_ns=t0 - k * STATE_NS, trial=-1, running=False, objects=[])
        for k in (6, 5, 4)
    ]
    # the trial's first states are shown before it runs
    states = [msgspec.structs.replace(s, running=False) if i < 3 else s for i, s in enumerate(states)]
    # The eye tracker's clock, from before the first state on: a steady 75 Hz from a start between
    # two whole nanoseconds (the offline grid counts from the first sample's whole ns, so a sample
    # can fall 1 ns before its grid point), and samples lost on the way (the window must still
    # span 4 s). A jittering clock is another matter: the offline grid interpolates it.
    early = 12
    gaze = _steady([gaze[0]] * early + gaze, start=t0 - early * NS / 75 + 0.5)
    arrivals: list[tuple[int, GameState | ScreenGaze]] = [(g.t_ns, g) for g in gaze]
    arrivals += [(s.t_ns + STATE_LAG_NS, s) for s in early_states + states]
    arrivals.sort(key=lambda a: a[0])
    predictor = load_live_predictor(model_dir, model)
    keys = SessionKeys("live")
    intents: list[IntentPrediction] = []
    with RecordingWriter(out, read_metadata(trial)[SESSION_METADATA]) as w:
        for t, msg in arrivals:
            if isinstance(msg, GameState):
                predictor.on_state(msg)
                w.write(keys.data(*GAME_STATE), msg, msg.t_ns)
                continue
            w.write(keys.data(*FUSION_GAZE), msg, t)
            intent = predictor.on_gaze(msg)
            if intent is not None:
                intents.append(intent)
                w.write(keys.data(*(INTENT_PICK if intent.action == "pick" else INTENT_PLACE)), intent, t)
        for event in (m for m in msgs if isinstance(m, GameEvent)):
            w.write(keys.data(*GAME_EVENTS), event, event.t_ns)
    return intents


@pytest.mark.parametrize("model", ["joint", "svm"])
def test_live_predictions_are_the_offline_ones(
    study: Path, model_dir: Path, tmp_path: Path, model: str
) -> None:
    trial = study / "P01" / "trial1.mcap"
    out = tmp_path / "session.mcap"
    intents = _session_like(trial, out, model, model_dir)
    assert {i.action for i in intents} == {"pick", "place"}
    # none before the game runs, then one at every gaze sample
    first_state = next(r.message for r in read_messages(trial) if isinstance(r.message, GameState))
    running_from = first_state.t_ns + 3 * STATE_NS
    assert min(i.state_t_ns or 0 for i in intents) >= running_from
    agreement = offline_agreement(out, model_dir)
    assert agreement.samples == len(intents) > 1000
    assert agreement.same_action == agreement.samples
    assert agreement.agree == agreement.samples, agreement


def test_a_new_trial_starts_an_empty_history(study: Path, model_dir: Path) -> None:
    predictor = load_live_predictor(model_dir, "joint")
    for trial in (study / "P00" / "trial1.mcap", study / "P00" / "trial2.mcap"):
        _, streams = load_trial(trial)
        first = streams.states[0]
        predictor.on_state(first)
        predictor.on_gaze(msgspec.structs.replace(streams.gaze[0], t_ns=first.t_ns))
        assert predictor.rings.ids == tuple(o.id for o in first.objects)
        valid = ~np.isnan(np.array(list(predictor.rings.windows().values())))
        # only the sample just taken: nothing of the trial before
        assert valid[:, :-1].sum() == 0
        for state in streams.states[1:200]:
            predictor.on_state(state)
        for gaze in streams.gaze[1:200]:
            predictor.on_gaze(gaze)
