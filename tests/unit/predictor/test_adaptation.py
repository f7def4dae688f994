"""The adaptation mode (``evaluate --adapt``): each held-out participant's first trial joins the
training, their later trials are scored, and nothing scored is ever trained on."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from predictor.cli import evaluate_main
from predictor.episodes import load_dataset
from predictor.evaluate.config import EvalConfig
from predictor.evaluate.run import first_trials, plan_adaptation
from predictor.evaluate.sweep import fit_models
from predictor.models import FeatureParams, scores
from predictor.rows import build_rows


def test_the_first_trial_is_each_participants_earliest(study: Path) -> None:
    dataset = load_dataset([study])  # practice trials are not among the evaluated ones
    first = first_trials(dataset, dataset.episodes)
    chosen = {(dataset.participant(e), e.trial) for e, f in zip(dataset.episodes, first, strict=True) if f}
    by_person: dict[str, list[int]] = {}
    for k, t in enumerate(dataset.trials):
        by_person.setdefault(t.info.participant, []).append(k)
    earliest = {(p, min(ks, key=lambda k: dataset.trials[k].info.trial)) for p, ks in by_person.items()}
    assert chosen == earliest and len(earliest) == 3 and first.any() and not first.all()


def test_the_adaptation_never_trains_on_a_scored_trial(study: Path) -> None:
    dataset = load_dataset([study])
    config = EvalConfig(FeatureParams(window_s=1.0), max_prior_s=0.0, models=("svm", "joint", "dwell"))
    rows = build_rows(dataset, "pick", 75, 0)
    first = first_trials(dataset, rows.episodes)
    participants = np.array([dataset.participant(e) for e in rows.episodes])
    plain, adapted = plan_adaptation(dataset, rows, config)
    assert plain.folds == adapted.folds and plain.adaptations is None and adapted.adaptations is not None
    scored_all: list[int] = []
    for (train, scored), adaptation in zip(adapted.folds, adapted.adaptations, strict=True):
        assert adaptation is not None and adaptation.copies >= 1
        own = adaptation.episodes
        held_out = set(participants[scored])
        assert not set(train) & set(scored) and not set(own) & set(scored)
        assert set(participants[own]) == held_out and not held_out & set(participants[train])
        assert first[own].all() and not first[scored].any()
        everything = np.flatnonzero(np.isin(participants, list(held_out)))
        assert sorted([*own, *scored]) == everything.tolist()
        scored_all += scored.tolist()
        # the fit depends on the training and the first trial only: scrambled scored trials change nothing
        train_rows, own_rows = rows.rows_of(train), rows.rows_of(own)
        models = fit_models(rows, train_rows, config, "pick", None, own_rows, adaptation.copies)
        scrambled = rows.segments.copy()
        scored_rows = rows.rows_of(scored)
        rng = np.random.default_rng(0)
        scrambled[scored_rows] = rng.uniform(0, 400, scrambled[scored_rows].shape).astype(np.float32)
        again = fit_models(
            replace(rows, segments=scrambled), train_rows, config, "pick", None, own_rows, adaptation.copies
        )
        probe = rows.rows_of(scored)
        for name in ("svm", "joint"):
            groups = rows.episode[probe]
            np.testing.assert_array_equal(
                scores(models[name], rows.X(0, probe), groups), scores(again[name], rows.X(0, probe), groups)
            )
        # and the first trial does change it
        without = fit_models(rows, train_rows, config, "pick")
        assert not np.array_equal(
            scores(models["joint"], rows.X(0, probe), rows.episode[probe]),
            scores(without["joint"], rows.X(0, probe), rows.episode[probe]),
        )
    assert sorted(scored_all) == np.flatnonzero(~first).tolist()  # every later trial, once


def test_the_report_gives_both_and_the_gain(study: Path, tmp_path: Path) -> None:
    code = evaluate_main(
        [study], tmp_path, "participant", None, max_prior_s=0.1, compare_gaps=False, window_s=1.0, adapt=True
    )
    assert code == 0
    report = json.loads((tmp_path / "report.json").read_text())
    dataset = load_dataset([study])
    for action in ("pick", "place"):
        block = report["adaptation"][action]
        later = int((~first_trials(dataset, dataset.of(action))).sum())
        assert (
            block["n_episodes"] == later
            and block["n_first_trial_episodes"] == len(dataset.of(action)) - later
        )
        assert set(block["unadapted"]) == set(block["adapted"]) == {"svm", "boost", "joint"}
        assert {"nearest", "dwell"} <= set(block["baselines"])
        for model, gain in block["gain"].items():
            before, after = block["unadapted"][model], block["adapted"][model]
            assert len(gain) == len(block["t_prior_s"]) == len(before)
            assert gain == [round(b - a, 6) for a, b in zip(before, after, strict=True)]
    # the existing contract is unchanged beside it
    assert set(report["protocols"]) == {"participant"}
