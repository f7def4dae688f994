"""The baselines with the SVM's context (``nearest_valid``, ``dwell_valid``) against the plain ones."""

from __future__ import annotations

import numpy as np

from predictor.models import FeatureParams, make_model

W = 3
FAR = 500.0


def _place_rows(distances: list[list[float]], matches: list[int], complete: list[int]) -> np.ndarray:
    no_order = np.full((len(matches), 2), -1.0)
    return np.hstack([np.asarray(distances), np.c_[matches, complete], no_order]).astype(np.float64)


def _scores(name: str, X: np.ndarray, action: str = "place") -> np.ndarray:
    params = FeatureParams(window_s=W / 75.0)
    model = make_model(name, action, params).fit(X, np.zeros(len(X)))  # type: ignore[arg-type]
    return np.asarray(model.decision_function(X))


def test_valid_baselines_ignore_a_looked_at_invalid_candidate() -> None:
    # the gaze rests on cell 0, whose type is not the held piece's; cell 1 matches and is open
    X = _place_rows([[0.0, 0.0, 0.0], [FAR, FAR, 200.0], [FAR, FAR, FAR]], [0, 1, 1], [0, 0, 1])
    assert np.argmax(_scores("nearest", X)) == 0 and np.argmax(_scores("dwell", X)) == 0
    assert np.argmax(_scores("nearest_valid", X)) == 1 and np.argmax(_scores("dwell_valid", X)) == 1
    # cell 2 matches but is complete: never above the open one
    assert _scores("nearest_valid", X)[2] == -np.inf


def test_a_valid_candidate_without_gaze_still_beats_an_invalid_one() -> None:
    nan = float("nan")
    X = _place_rows([[0.0, 0.0, 0.0], [nan, nan, nan]], [0, 1], [0, 0])
    s = _scores("nearest_valid", X)
    assert s[1] > s[0] and np.isfinite(s[1])
    assert np.argmax(_scores("nearest", X)) == 0


def test_pick_validity_is_having_an_open_matching_cell() -> None:
    # pick rows: own window, one partner window, n_partners and no order of steps; piece 0 is
    # looked at but has no partner
    X = np.array(
        [[0.0, 0.0, 0.0, np.nan, np.nan, np.nan, 0.0, -1, -1], [FAR, FAR, 90.0, FAR, FAR, FAR, 1.0, -1, -1]]
    )
    assert np.argmax(_scores("nearest", X, "pick")) == 0
    assert np.argmax(_scores("nearest_valid", X, "pick")) == 1
