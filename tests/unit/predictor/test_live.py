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
from predictor.live import GazeGrid
from predictor.role import load_live_predictor
from predictor.series import grid_ns, resample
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


def _stream(rng: np.random.Generator, n: int, jitter_ns: float) -> list[ScreenGaze]:
    """``n`` samples at 75 Hz from a start between whole ns, each ``jitter_ns`` off at random,
    some lost, some invalid (single ones and blinks)."""
    k = np.arange(n)
    t = np.round(5e9 + 0.37 + k * NS / 75 + rng.uniform(-jitter_ns, jitter_ns, n)).astype(np.int64)
    keep = rng.random(n) > 0.03
    keep[50:58] = False  # a burst of lost samples
    valid = rng.random(n) > 0.05
    valid[200:230] = False  # a blink
    xy = np.cumsum(rng.normal(0, 20, (n, 2)), axis=0)
    return [
        ScreenGaze(
            t_ns=int(t[i]),
            seq=i,
            x_mm=float(xy[i, 0]) if valid[i] else None,
            y_mm=float(xy[i, 1]) if valid[i] else None,
            valid=bool(valid[i]),
            on_screen=True,
        )
        for i in range(n)
        if keep[i]
    ]


@pytest.mark.parametrize("jitter_ns", [0.0, 300_000.0, 2_000_000.0])
@pytest.mark.parametrize("seed", range(3))
def test_the_gaze_grid_ends_as_the_offline_one(seed: int, jitter_ns: float) -> None:
    gaze = _stream(np.random.default_rng(seed), 600, jitter_ns)
    grid = GazeGrid(75.0, 300)
    points: dict[int, tuple[int, tuple[float, float] | None]] = {}
    newest: list[tuple[int, int]] = []
    for g in gaze:
        made = grid.add(g)
        points.update({k: (t, xy) for k, t, xy in made})
        newest.append((g.t_ns, max(points)))
    t = np.array([g.t_ns for g in gaze])
    xy = np.array([(g.x_mm, g.y_mm) if g.valid else (np.nan, np.nan) for g in gaze], dtype=np.float64)
    offline_t = grid_ns(int(t[0]), int(t[-1]), 75.0)
    offline = resample(t, xy, offline_t)
    assert [points[k][0] for k in range(len(offline_t))] == offline_t.tolist()
    live = np.array([points[k][1] or (np.nan, np.nan) for k in range(len(offline_t))])
    np.testing.assert_array_equal(np.isnan(live), np.isnan(offline))
    np.testing.assert_allclose(live, offline, rtol=0, atol=1e-9, equal_nan=True)
    # each sample's newest point is the one nearest it
    for sample_ns, k in newest:
        assert abs(points[k][0] - sample_ns) <= grid.close_ns < abs(grid.point_ns(k + 1) - sample_ns)


def test_a_sample_older_than_the_last_is_counted_and_left_out() -> None:
    grid = GazeGrid(75.0, 300)
    first = ScreenGaze(t_ns=NS, seq=0, x_mm=1.0, y_mm=2.0, valid=True, on_screen=True)
    assert [(k, xy) for k, _, xy in grid.add(first)] == [(0, (1.0, 2.0))]
    again = msgspec.structs.replace(first, seq=1, x_mm=50.0)
    assert grid.add(again) == [] and grid.add(msgspec.structs.replace(again, t_ns=NS - 5)) == []
    assert grid.out_of_order == 2
    later = msgspec.structs.replace(first, seq=2, t_ns=NS + NS // 75, x_mm=3.0)
    assert [(k, xy) for k, _, xy in grid.add(later)] == [(1, (3.0, 2.0))]


def test_a_glitch_in_the_gaze_clock_costs_no_more_than_a_window(study: Path, model_dir: Path) -> None:
    """A sample stamped an hour ahead makes at most a window of gaps, and the samples after it,
    back on the clock, start a new history instead of being left out for an hour."""
    predictor = load_live_predictor(model_dir, "joint")
    _, streams = load_trial(study / "P00" / "trial1.mcap")
    for state in streams.states[:40]:
        predictor.on_state(state)
    gaze = [g for g in streams.gaze[:120] if g.valid]
    for g in gaze[:60]:
        predictor.on_gaze(g)
    ahead = msgspec.structs.replace(gaze[60], t_ns=gaze[60].t_ns + 3600 * NS)
    assert predictor.on_gaze(ahead) is not None
    assert predictor.rings.count - 1 == predictor.grid.next_k - 1 > 3600 * 75
    made = [predictor.on_gaze(g) for g in gaze[61:]]
    assert predictor.clock_restarts == 1 and predictor.grid.out_of_order == 0
    assert all(p is not None for p in made)
    valid = ~np.isnan(np.array(list(predictor.rings.windows().values())))
    # the new history: only the points since the restart, the newest a sample
    since = predictor.grid.next_k
    assert since <= (gaze[-1].t_ns - gaze[61].t_ns) * 75 / NS + 2
    assert valid[:, -1].all() and valid[:, :-since].sum() == 0 and valid[:, -since:].any()
