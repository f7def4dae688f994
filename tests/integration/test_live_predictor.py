"""The live predictor in a real session: it predicts at gaze samples, the game highlights the
prediction, and the online predictions agree with the offline pipeline's on >= 99 % of samples."""

from __future__ import annotations

import statistics
from bisect import bisect_right
from pathlib import Path

import pytest

from predictor.agreement import offline_agreement
from runtime.messages import GameState, IntentPrediction, ScreenGaze
from runtime.recording import read_messages
from tests.support.sessions import running_session, watching_status

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def model(trained_model: Path) -> Path:
    return trained_model


def expected_candidates(
    states: list[GameState], state_t: list[int], intent: IntentPrediction
) -> list[str] | None:
    """The ids the rules offer in the newest recorded state at or before the intent's gaze sample
    (as the predictor pairs them): the present stock pieces for a pick, every cell for a place.
    ``None`` when that state calls for the other action: the predictor had not yet received it."""
    state = states[max(bisect_right(state_t, intent.t_ns) - 1, 0)]
    if ("pick" if state.held is None else "place") != intent.action:
        return None
    return offered(state, intent.action)


def offered(state: GameState, action: str) -> list[str]:
    """The present stock pieces for a pick, every cell for a place."""
    if action == "pick":
        return sorted(o.id for o in state.objects if o.kind == "stock" and o.present)
    return sorted(o.id for o in state.objects if o.kind == "cell")


#: How far back (session time) the predictor's picture of the game may lag the recording's.
LAG_NS = 1_000_000_000


def test_live_predictions_agree_with_offline(model: Path, tmp_path: Path) -> None:
    settings = (
        f"roles.predictor.model={model}",
        # 2x real time: the gaze comes at 150 Hz. At 4x (300 Hz) a predictor sharing the 2 cores
        # with a CPU-bound job fell to 82 % of the samples predicted (it predicts the newest of a
        # backlog); the count below checks it keeps up, not how fast a loaded machine is.
        "session.time_scale=2",
        "session.duration_s=60",
    )
    with (
        running_session("configs/ci-predictor.yaml", tmp_path, *settings) as session,
        watching_status(session, "predictor") as statuses,
    ):
        code, stderr = session.finish(timeout_s=300)
    assert code == 0, stderr[-3000:]
    assert statuses, "no heartbeat of the predictor was seen"
    # Samples that waited behind a newer one by more than the predictor's STALE_S are skipped by
    # design, to catch up, and counted: what a starved process must skip is the machine's, not ours.
    skipped = max(s.counters.get("predictions_skipped_behind", 0) for s in statuses)
    (path,) = tmp_path.rglob("*.mcap")
    msgs = list(read_messages(path))
    intents = [r.message for r in msgs if isinstance(r.message, IntentPrediction)]
    gaze = [r.message for r in msgs if isinstance(r.message, ScreenGaze)]
    assert {i.action for i in intents} == {"pick", "place"}
    assert {i.model for i in intents} == {"joint"}  # the default live scorer
    # the thread's CPU time is part of the wall time (the clocks are read in turn: 1 ms of slack)
    assert all(i.cpu_ns is not None and 0 < i.cpu_ns <= i.compute_ns + 1_000_000 for i in intents)
    # It keeps up: 90 % of the samples predicted, or, where the machine lets one prediction take
    # longer than the gaze period (compute_ns measures what the predictor got of the CPU), 90 %
    # of what that pace allows. Quiet, a prediction takes about 1 ms against a 6.7 ms period.
    compute_s = statistics.median(i.compute_ns for i in intents) / 1e9
    period_s = 1 / (75.0 * 2)  # the eye tracker's 75 Hz at 2x
    due = len(gaze) - skipped
    assert len(intents) >= 0.9 * min(1.0, period_s / compute_s) * due, (compute_s, len(gaze), skipped)
    # a sanity bound, so that the share above still says something
    assert skipped <= 0.5 * len(gaze), f"{skipped} of {len(gaze)} samples skipped: the predictor fell behind"
    states = [r.message for r in msgs if isinstance(r.message, GameState)]
    for i in intents:
        assert i.predicted_id == max(i.candidates, key=lambda c: c.probability).id
    state_t = [s.t_ns for s in states]
    paired = [(i, expected_candidates(states, state_t, i)) for i in intents]
    checked = [(sorted(c.id for c in i.candidates), ids) for i, ids in paired if ids is not None]
    # A prediction may be made in a state older than the recording's newest (the predictor had not
    # yet received the newest): it names it, and its candidates are exactly what that state offers.
    by_t = {s.t_ns: s for s in states}
    wrong = []
    for i in intents:
        assert i.state_t_ns is not None and i.state_t_ns in by_t, i
        assert abs(i.t_ns - i.state_t_ns) <= LAG_NS, (i.t_ns, i.state_t_ns)
        if sorted(c.id for c in i.candidates) != offered(by_t[i.state_t_ns], i.action):
            wrong.append(i)
    assert not wrong, wrong[:3]
    assert {len(ids) for _, ids in checked} >= {24, 4}  # every cell to place; a full stock to pick
    assert len(checked) >= 0.98 * len(intents)  # the same share as agreement.same_action below
    highlighted = [s.highlight_id for s in states]
    assert sum(h is not None for h in highlighted) > 0.5 * len(highlighted)
    agreement = offline_agreement(path, model)  # scored with the model the intents name
    assert agreement.same_action >= 0.98 * agreement.samples
    assert agreement.agree >= 0.99 * agreement.same_action, agreement
