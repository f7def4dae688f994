"""The sweep's shortcuts equal the models' own paths; the held-out calibration keeps episodes whole."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from predictor.episodes import load_dataset
from predictor.evaluate import Restriction, score_sweep
from predictor.features import PickProfile, PlaceProfile
from predictor.models import FeatureParams, calibration_split, fit_model, make_model
from predictor.rows import RowSet, build_rows
from predictor.sweep import BaselineSweep, ProfileSweep

SHIFTS = (0, 1, 7, 29, 30)


@pytest.fixture(scope="module")
def rows(study: Path) -> dict[str, RowSet]:
    ds = load_dataset([study])
    return {a: build_rows(ds, a, 300, 30) for a in ("pick", "place")}


@pytest.mark.parametrize("action", ["pick", "place"])
@pytest.mark.parametrize("fill", ["hold", "zero"])
@pytest.mark.parametrize("joint", [False, True], ids=["paper", "joint"])
def test_profile_sweep_is_the_transformer(
    rows: dict[str, RowSet], action: str, fill: str, joint: bool
) -> None:
    """The paper's profiles, and the joint model's (the row's context columns appended)."""
    r = rows[action]
    if action == "pick":
        features = PickProfile(gap_fill=fill, context=joint).fit(r.X(0))
    else:
        features = PlaceProfile(gap_fill=fill, order=joint).fit(r.X(0))
    test = np.arange(0, len(r.y), 2)
    sweep = ProfileSweep.of(r, test, features)
    assert sweep is not None
    for s in SHIFTS:
        expected = features.transform(r.X(s, test))
        got = sweep.at(s)
        assert got.dtype == expected.dtype
        np.testing.assert_array_equal(got, expected)  # bit for bit: the same floats, sliced


@pytest.mark.parametrize("action", ["pick", "place"])
@pytest.mark.parametrize("joint", [False, True], ids=["paper", "joint"])
def test_profile_sweep_is_the_transformer_with_gaps_opening_windows(
    rows: dict[str, RowSet], action: str, joint: bool
) -> None:
    """Gaps cut into every channel where some windows of the sweep open, of every length up to
    longer than a window: the masked leads (and a pick's best partner among masked windows)."""
    r = rows[action]
    seg = r.segments.copy()
    rng = np.random.default_rng(1)
    length = seg.shape[2]
    for i in range(len(seg)):
        for c in range(seg.shape[1]):
            opens = length - r.window - int(rng.integers(0, r.max_shift + 1))
            seg[i, c, opens : opens + int(rng.integers(1, r.window + 40))] = np.nan
    r = dataclasses.replace(r, segments=seg)
    if action == "pick":
        features = PickProfile(context=joint).fit(r.X(0))
    else:
        features = PlaceProfile(order=joint).fit(r.X(0))
    test = np.arange(len(r.y))
    sweep = ProfileSweep.of(r, test, features)
    assert sweep is not None
    for s in range(r.max_shift + 1):
        np.testing.assert_array_equal(sweep.at(s), features.transform(r.X(s, test)))


def test_interpolation_takes_the_transformer_path(rows: dict[str, RowSet]) -> None:
    features = PlaceProfile(gap_fill="interpolate").fit(rows["place"].X(0))
    assert ProfileSweep.of(rows["place"], np.arange(4), features) is None


@pytest.mark.parametrize("action", ["pick", "place"])
@pytest.mark.parametrize("name", ["nearest", "dwell", "nearest_valid", "dwell_valid", "next_step"])
def test_baseline_sweep_is_the_baseline(rows: dict[str, RowSet], action: str, name: str) -> None:
    r = rows[action]
    model = make_model(name, action, FeatureParams()).fit(r.X(0), r.y)  # type: ignore[arg-type]
    test = np.arange(len(r.y))
    sweep = BaselineSweep.of(r, test, model)
    assert sweep is not None
    for s in SHIFTS:
        np.testing.assert_array_equal(sweep.at(s), model.decision_function(r.X(s, test)))


def test_calibration_split_keeps_episodes_whole(rows: dict[str, RowSet]) -> None:
    r = rows["place"]
    fit_rows, cal_rows = calibration_split(r.y, r.episode, random_state=0)
    assert not set(r.episode[fit_rows]) & set(r.episode[cal_rows])
    assert len(fit_rows) + len(cal_rows) == len(r.y)
    assert 0.1 < len(cal_rows) / len(r.y) < 0.3
    model = fit_model("svm", "place", FeatureParams(), r.X(0), r.y, r.episode)
    assert len(model[-1].calibrated_classifiers_) == 1  # one SVC, one sigmoid
    assert model.predict_proba(r.X(0)[:5]).shape == (5, 2)


def test_restriction_counts_what_it_changes(rows: dict[str, RowSet]) -> None:
    r = rows["place"]
    svm = fit_model("svm", "place", FeatureParams(), r.X(0), r.y, r.episode)
    test = np.arange(len(r.y))
    full, _ = score_sweep(r, test, {"svm": svm}, 31)
    check = Restriction.empty([0, 30])
    restricted, _ = score_sweep(r, test, {"svm": svm}, 31, restriction=check)
    np.testing.assert_array_equal(restricted["svm"][0], full["svm"][0])  # shift 0: every candidate
    assert check.n.tolist() == [len(r.episodes)] * 2
    assert check.correct_full[1] == full["svm"][30].sum()
    assert check.correct_restricted[1] == restricted["svm"][30].sum()
    # an invalid cell is never the label, so restricting can only turn wrong predictions right
    assert (restricted["svm"] >= full["svm"]).all()
