"""Intent prediction on real people: six GAIPAT participants imported, then evaluated with
participants held out, as a user runs it (``blockcopy import gaipat`` then ``blockcopy evaluate``).

The data are read at test time from ``$BLOCKCOPY_GAIPAT_DIR``, else ``../shared/data/gaipat`` beside
the repository, and never committed; the test is skipped when they are absent
(see tests/support/testdata.py).
"""

from __future__ import annotations

import json

import pytest

from devices.gaipat import import_gaipat_main
from predictor.cli import evaluate_main
from predictor.gaipat_rules import GAIPAT_SIGMA_MM
from predictor.models import MODELS
from tests.support.testdata import GAIPAT_DIR, requires_gaipat

DATA = GAIPAT_DIR
#: Three remote and three head-mounted participants, sitting and standing.
PARTICIPANTS = ["6581999", "19379603", "30587763", "6184491", "21053630", "245213"]
MAX_PRIOR_S = 0.2

pytestmark = requires_gaipat


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> dict:
    root = tmp_path_factory.mktemp("gaipat")
    assert import_gaipat_main(DATA, root / "rec", PARTICIPANTS) == 0
    status = evaluate_main(
        [root / "rec"], root / "eval", "participant", max_prior_s=MAX_PRIOR_S, compare_gaps=False
    )
    assert status == 0
    assert (root / "eval" / "accuracy_participant.png").stat().st_size > 0
    return json.loads((root / "eval" / "report.json").read_text())


def test_report_shape(report: dict) -> None:
    assert list(report["protocols"]) == ["participant"]
    assert report["features"]["sigma_mm"] == GAIPAT_SIGMA_MM  # the GAIPAT rules' σ, not the paper's
    assert sorted(report["dataset"]["participants"]) == sorted(PARTICIPANTS)
    n_shifts = round(MAX_PRIOR_S * report["features"]["rate_hz"]) + 1
    for action in ("pick", "place"):
        block = report["protocols"]["participant"][action]
        assert len(block["t_prior_s"]) == n_shifts
        assert set(block["accuracy"]) == set(MODELS)
        assert all(len(acc) == n_shifts for acc in block["accuracy"].values())
        assert block["n_episodes"] > 200


def test_per_setup_block(report: dict) -> None:
    for action in ("pick", "place"):
        block = report["protocols"]["participant"][action]
        setups = block["per_setup"]
        assert set(setups) == {"remote", "head_mounted"}
        assert sum(s["n_episodes"] for s in setups.values()) == block["n_episodes"]
        for s in setups.values():
            assert set(s["accuracy"]) == set(block["accuracy"])
            assert 0 < s["chance"] <= 1


def test_figure_aware_pick_candidates(report: dict) -> None:
    pick = report["protocols"]["participant"]["pick"]
    # Only the blocks the figure still needs compete (median 5), not all ~19 free blocks.
    assert pick["chance_uniform"] > 0.2


def test_model_beats_chance(report: dict) -> None:
    pick = report["protocols"]["participant"]["pick"]
    for model in ("svm", "boost"):
        assert pick["accuracy"][model][0] > pick["chance"] + 0.15, (model, pick["accuracy"][model][0])
    # per setup, on three people each (trained on five): the remote trackers' picks are hard (the
    # whole subset: docs/gaipat.md), so only the better learned model has to beat chance there
    for setup in pick["per_setup"].values():
        assert max(setup["accuracy"][m][0] for m in ("svm", "boost")) > setup["chance"] + 0.05, setup
    # The held block's type decides most places (chance ~84 %): the models must still do better.
    place = report["protocols"]["participant"]["place"]
    for setup in place["per_setup"].values():
        assert max(setup["accuracy"][m][0] for m in ("svm", "boost")) > setup["chance"], setup
