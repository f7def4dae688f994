"""Every protocol's cross-validation of both actions (:func:`evaluate`), and saved models scored
without one (:func:`evaluate_saved`)."""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from predictor.breakdown import accuracy_curves
from predictor.dataset import ACTIONS, Action, Dataset, Episode
from predictor.errors import EvaluationError
from predictor.evaluate.config import EvalConfig, SweepResult
from predictor.evaluate.folds import Adaptation, CrossValidation, Inner, plan, run_all, score_saved
from predictor.evaluate.outcome import action_report
from predictor.evaluate.select import feature_grid
from predictor.models import (
    LEARNED,
    make_model,
)
from predictor.protocols import splits
from predictor.rows import RowSet, build_rows

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Evaluation:
    """The report's ``protocols`` block, example prediction profiles per action (from the first
    protocol), the gap-filling comparison (``None`` when no fills were asked for) and the
    ``nested`` block (``None`` unless asked for): every protocol again, with each model's feature
    parameters chosen inside each training fold (:mod:`predictor.evaluate.select`)."""

    protocols: dict[str, Any]
    examples: dict[str, dict[int, NDArray[np.float64]]]
    gap_fill_comparison: dict[str, Any] | None
    nested: dict[str, Any] | None = None
    #: The adaptation mode (None unless asked for): see :func:`adaptation_report`.
    adaptation: dict[str, Any] | None = None


def evaluate(
    dataset: Dataset,
    protocols: tuple[str, ...],
    config: EvalConfig,
    gap_fills: tuple[str, ...] = (),
    gap_models: tuple[str, ...] = ("svm", "dwell"),
    nested: bool = False,
    adapt: bool = False,
) -> Evaluation:
    """Every protocol's cross-validation of both actions and, for each of ``gap_fills``, the accuracy
    at t_prior = 0 (``kfold5``) of ``gap_models`` with tracking gaps filled that way, all folds in one
    pool. The configured fill's comparison is read off the ``kfold5`` sweep at shift 0 when that runs
    (the same folds, models and seed, so the same numbers)."""
    config = for_task(config, dataset)
    w = config.features.window
    cvs: list[CrossValidation] = []
    keys: list[tuple[str, str, Action]] = []  # (what: sweep, gaps, nested, adapt; protocol or fill; action)
    nested_config = replace(config, feature_grid=feature_grid(config.features))
    for action in ACTIONS:
        rows = build_rows(dataset, action, w, config.max_shift)
        if adapt:
            for name, cv in zip(
                ("unadapted", "adapted"), plan_adaptation(dataset, rows, config), strict=True
            ):
                cvs.append(cv)
                keys.append(("adapt", name, action))
        for protocol in protocols:
            log.info("%s %s: %d episodes, %d rows", protocol, action, len(rows.episodes), len(rows.y))
            cvs.append(plan(dataset, rows, protocol, config))
            keys.append(("sweep", protocol, action))
            if nested:
                cvs.append(plan(dataset, rows, protocol, nested_config))
                keys.append(("nested", protocol, action))
    chosen = tuple(m for m in gap_models if m in config.models)
    reused = config.features.gap_fill if "kfold5" in protocols else None
    for fill in gap_fills:
        if fill == reused:
            continue
        params = replace(config.features, gap_fill=fill)
        cfg = replace(config, features=params, max_prior_s=0.0, models=chosen, restrict_svm=False)
        for action in ACTIONS:
            cvs.append(plan(dataset, build_rows(dataset, action, w, 0), "kfold5", cfg))
            keys.append(("gaps", fill, action))
    out: dict[str, Any] = {}
    nested_out: dict[str, Any] = {}
    examples: dict[str, dict[int, NDArray[np.float64]]] = {}
    gaps: dict[str, Any] = {}
    adapted: dict[Action, dict[str, tuple[CrossValidation, SweepResult]]] = {}
    for (what, name, action), cv, result in zip(keys, cvs, run_all(cvs), strict=True):
        rows = cv.rows
        if what == "adapt":
            adapted.setdefault(action, {})[name] = (cv, result)
            continue
        if what == "gaps":
            gaps.setdefault(name, {})[action] = _at_zero(rows, result, chosen)
            continue
        if what == "nested":
            block = action_report(rows, result, config.features.rate_hz, dataset)
            nested_out.setdefault(name, {})[action] = block
            continue
        protocol = name
        out.setdefault(protocol, {})[action] = action_report(rows, result, config.features.rate_hz, dataset)
        examples.setdefault(action, result.examples)
        if protocol == "kfold5" and reused in gap_fills:
            gaps.setdefault(reused, {})[action] = _at_zero(rows, result, chosen)
    comparison = {fill: gaps[fill] for fill in gap_fills} if gap_fills else None
    adaptation: dict[str, Any] | None = (
        {a: adaptation_report(dataset, both, config.features.rate_hz) for a, both in adapted.items()}
        if adapt
        else None
    )
    return Evaluation(out, examples, comparison, nested_out if nested else None, adaptation)


def for_task(config: EvalConfig, dataset: Dataset) -> EvalConfig:
    """``config`` without the ``next_step`` baseline when no episode's task has an order of steps
    (the block-copy game): there it would tie every candidate, a coin toss that says nothing."""
    ordered = any(e.context.step_rank for e in dataset.episodes)
    if ordered or "next_step" not in config.models:
        return config
    return replace(config, models=tuple(m for m in config.models if m != "next_step"))


def first_trials(dataset: Dataset, episodes: Sequence[Episode]) -> NDArray[np.bool_]:
    """Per episode, whether it is of its participant's first trial: their practice trial where
    there is one (the block-copy study's), else their earliest recording by session and trial
    (GAIPAT's first figure)."""
    first: dict[str, tuple[bool, str, int, int]] = {}
    for k, trial in enumerate(dataset.trials):
        info = trial.info
        key = (not info.practice, info.session, info.trial, k)
        if info.participant not in first or key < first[info.participant]:
            first[info.participant] = key
    chosen = {v[3] for v in first.values()}
    return np.array([e.trial in chosen for e in episodes], dtype=bool)


def plan_adaptation(
    dataset: Dataset, rows: RowSet, config: EvalConfig
) -> tuple[CrossValidation, CrossValidation]:
    """The adaptation mode's two cross-validations over the same folds (participants held out,
    as ``participant``) and the same scored episodes, every held-out participant's trials after
    their first: ``unadapted`` trains on the other participants only; ``adapted`` adds the
    held-out participants' first trial, weighted to count as much as one other participant
    (:data:`Adaptation.copies`). Neither ever trains on a scored trial."""
    participants = np.asarray([dataset.participant(e) for e in rows.episodes])
    first = first_trials(dataset, rows.episodes)
    plain: list[tuple[NDArray[np.int64], NDArray[np.int64]]] = []
    adaptations: list[Adaptation | None] = []
    for train, test in splits("participant", list(participants), config.n_folds, config.seed):
        scored, own = test[~first[test]], test[first[test]]
        if not len(scored):
            continue
        per_person = len(train) / max(1, len(set(participants[train])))
        people = max(1, len(set(participants[own])))
        copies = max(1, round(per_person * people / max(1, len(own))))
        plain.append((train, scored))
        adaptations.append(Adaptation(own, copies))
    if not plain:
        raise EvaluationError("the adaptation mode needs participants with more than one trial")
    inner = Inner("participant", participants)
    return (
        CrossValidation(rows, config, tuple(plain), inner),
        CrossValidation(rows, config, tuple(plain), inner, tuple(adaptations)),
    )


def adaptation_report(
    dataset: Dataset, both: dict[str, tuple[CrossValidation, SweepResult]], rate_hz: float
) -> dict[str, Any]:
    """The report's ``adaptation`` block of one action: per model, the accuracy at each t_prior of
    the unadapted and the adapted model on the same episodes (every participant's trials after
    their first), and the gain (adapted minus unadapted), overall and per setup."""
    (cv, plain), (_, adapted) = both["unadapted"], both["adapted"]
    rows = cv.rows
    n_shifts = next(iter(plain.correct.values())).shape[0]
    scored_eps = np.zeros(len(rows.episodes), dtype=bool)
    for _, test in cv.folds:
        scored_eps[test] = True
    scored = rows.scored(n_shifts)
    learned = [m for m in plain.correct if m in LEARNED]
    setups = np.array([dataset.setup(e) for e in rows.episodes])

    def block(mask: NDArray[np.bool_]) -> dict[str, Any]:
        before = accuracy_curves({m: plain.correct[m] for m in learned}, scored, mask)
        after = accuracy_curves({m: adapted.correct[m] for m in learned}, scored, mask)
        others = {m: c for m, c in plain.correct.items() if m not in LEARNED}
        gain = {
            m: [
                None if a is None or b is None else round(b - a, 6)
                for a, b in zip(before[m], after[m], strict=True)
            ]
            for m in learned
        }
        return {
            "n_episodes": int(mask.sum()),
            "unadapted": before,
            "adapted": after,
            "gain": gain,
            "baselines": accuracy_curves(others, scored, mask),
        }

    report: dict[str, Any] = {
        "t_prior_s": [round(s / rate_hz, 6) for s in range(n_shifts)],
        "scored": "every participant's trials after their first (participants held out)",
        "copies": sorted({a.copies for a in (both["adapted"][0].adaptations or ()) if a is not None}),
        "n_first_trial_episodes": int(first_trials(dataset, rows.episodes).sum()),
        **block(scored_eps),
    }
    if any(setups):
        report["per_setup"] = {
            str(s or "unknown"): block(scored_eps & (setups == s)) for s in sorted(set(setups))
        }
    return report


def _at_zero(rows: RowSet, result: SweepResult, models: tuple[str, ...]) -> dict[str, Any]:
    """Accuracy at t_prior = 0 of ``models``, over all episodes and the low-chance ones."""
    low = np.array([e.low_chance for e in rows.episodes], dtype=bool)
    return {
        n: {"all": float(c[0].mean()), "low_chance": float(c[0, low].mean()) if low.any() else None}
        for n, c in result.correct.items()
        if n in models
    }


def evaluate_saved(
    dataset: Dataset,
    models: dict[str, dict[str, Any]],
    config: EvalConfig,
) -> tuple[dict[str, Any], dict[str, dict[int, NDArray[np.float64]]]]:
    """The ``model`` protocol: saved models (and the baselines) scored on every episode, no CV."""
    config = for_task(config, dataset)
    out: dict[str, Any] = {}
    examples: dict[str, dict[int, NDArray[np.float64]]] = {}
    for action in ACTIONS:
        if action not in models or not dataset.of(action):
            continue
        rows = build_rows(dataset, action, config.features.window, config.max_shift)
        fitted = dict(models[action])
        for name in config.models:
            if name not in fitted and name not in LEARNED:
                fitted[name] = make_model(name, action, config.features).fit(rows.X(0), rows.y)
        t0 = time.perf_counter()
        result = score_saved(rows, fitted, config)
        result.score_s = time.perf_counter() - t0  # wall time (the parts' own add up across workers)
        out[action] = action_report(rows, result, config.features.rate_hz, dataset)
        examples[action] = result.examples
    return out, examples
