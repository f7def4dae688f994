"""``blockcopy train`` and ``blockcopy evaluate``: plain functions the coordinator's argparse calls.

Both return an exit status: 0 on success, 2 when the input cannot be used (the error is logged).
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from predictor.dataset import ACTIONS, Dataset
from predictor.episodes import load_dataset
from predictor.errors import EvaluationError, PredictorError
from predictor.evaluate import EvalConfig, evaluate, evaluate_saved, training_set
from predictor.models import LEARNED, MODELS, FeatureParams, make_model, single_openmp
from predictor.models import fit as fit_estimator
from predictor.persist import library_versions, load_models, save_models
from predictor.plots import paper_points, plot_accuracy, plot_profiles, plot_reliability
from predictor.progress import stage
from predictor.protocols import PROTOCOLS
from predictor.rows import build_rows
from predictor.series import GAP_FILLS
from runtime.recording import RecordingError

log = logging.getLogger(__name__)
REPORT = "report.json"
#: The paper's σ, used when neither the user nor the recordings' task rules give one.
PAPER_SIGMA_MM = 60.0
#: Our default reading of tracking gaps (docs/predictor.md), when nothing else gives one.
PAPER_GAP_FILL = "hold"


def resolve_sigma_mm(sigma_mm: float | None, dataset: Dataset) -> float:
    """The user's σ, else the one the recordings' task rules suggest (GAIPAT: its blocks' size),
    else the paper's."""
    if sigma_mm is not None:
        return sigma_mm
    if dataset.vap_sigma_mm is None:
        log.warning("recordings of different tasks: σ = the paper's %g mm", PAPER_SIGMA_MM)
        return PAPER_SIGMA_MM
    return dataset.vap_sigma_mm


def resolve_gap_fill(gap_fill: str | None, dataset: Dataset) -> str:
    """The user's gap filling, else the one the recordings' task rules suggest, else ``hold``."""
    return gap_fill or dataset.gap_fill or PAPER_GAP_FILL


def train_main(
    recordings: list[Path],
    out: Path,
    *,
    models: Sequence[str] = LEARNED,
    sigma_mm: float | None = None,
    window_s: float = 4.0,
    rate_hz: float = 75.0,
    gap_fill: str | None = None,
    seed: int = 0,
    n_jobs: int = -1,
    joint_priors_s: Sequence[float] = (0.0,),
) -> int:
    """Fit the learned models on every episode of ``recordings`` (t_prior = 0) and save them to ``out``.

    ``sigma_mm``, ``gap_fill`` None: what the recordings' task rules suggest (:func:`resolve_sigma_mm`,
    :func:`resolve_gap_fill`). ``joint_priors_s``: the joint model is trained on the windows at
    each of these t_priors (:attr:`predictor.evaluate.EvalConfig.joint_priors_s`)."""
    try:
        unknown = [m for m in models if m not in LEARNED]
        if unknown:
            raise EvaluationError(f"cannot train {unknown}: trainable models are {list(LEARNED)}")
        dataset = load_dataset(recordings, rate_hz, n_jobs=n_jobs)
        params = FeatureParams(
            resolve_sigma_mm(sigma_mm, dataset), window_s, rate_hz, resolve_gap_fill(gap_fill, dataset)
        )
        config = EvalConfig(params, max(joint_priors_s, default=0.0), joint_priors_s=tuple(joint_priors_s))
        fitted: dict[str, dict[str, Any]] = {}
        bar = stage("fitting", len(ACTIONS) * len(models))
        with single_openmp():
            for action in ACTIONS:
                rows = build_rows(dataset, action, params.window, config.max_shift)
                every = np.arange(len(rows.y))
                sets = {shifts: training_set(rows, every, shifts) for shifts in {(0,), config.joint_shifts}}
                fitted[action] = {}
                for m in models:
                    model = make_model(m, action, params, seed)
                    data = sets[config.joint_shifts if m == "joint" else (0,)]
                    fitted[action][m] = fit_estimator(model, *data)
                    bar.advance()
        summary = {**_training_summary(dataset, recordings), "joint_priors_s": list(config.joint_priors_s)}
        manifest = save_models(Path(out), fitted, params, summary)
    except (PredictorError, RecordingError, ValueError) as err:
        log.error("train: %s", err)
        return 2
    log.info("train: saved %s", manifest)
    return 0


def _training_summary(dataset: Dataset, recordings: Sequence[Path]) -> dict[str, Any]:
    return {"recordings": [str(p) for p in recordings], **dataset.summary()}


def evaluate_main(
    recordings: list[Path],
    out: Path,
    protocol: str = "both",
    model: Path | None = None,
    *,
    max_prior_s: float = 4.0,
    compare_gaps: bool = True,
    sigma_mm: float | None = None,
    window_s: float = 4.0,
    rate_hz: float = 75.0,
    gap_fill: str | None = None,
    seed: int = 0,
    n_jobs: int = -1,
    nested: bool = False,
    adapt: bool = False,
    joint_priors_s: Sequence[float] = (0.0,),
) -> int:
    """Evaluate on ``recordings`` and write ``out``/report.json and plots.

    ``protocol``: ``kfold5``, ``participant`` or ``both`` (cross-validation); ignored with ``model``
    (a directory written by :func:`train_main`), whose report's only protocol is ``model``.
    ``sigma_mm``, ``gap_fill`` None: what the recordings' task rules suggest (:func:`resolve_sigma_mm`,
    :func:`resolve_gap_fill`); with ``model``, the model's own. ``n_jobs``: worker processes for
    loading and for the folds (joblib's convention, -1: one per core). ``nested``: also every
    protocol with each model's σ and gap reading chosen inside each training fold (report ``nested``).
    ``adapt``: also the adaptation mode (report ``adaptation``, see
    :func:`predictor.evaluate.run.plan_adaptation`). ``joint_priors_s``: the t_priors whose windows
    the joint model is trained on (report ``training``).
    """
    out = Path(out)
    try:
        t0 = time.perf_counter()
        report = _run(
            recordings,
            protocol,
            model,
            max_prior_s,
            compare_gaps,
            sigma_mm,
            gap_fill,
            FeatureParams(PAPER_SIGMA_MM, window_s, rate_hz, PAPER_GAP_FILL),
            seed,
            out,
            n_jobs,
            nested,
            adapt,
            tuple(joint_priors_s),
        )
        report["timing_s"]["total"] = round(time.perf_counter() - t0, 3)
    except (PredictorError, RecordingError, ValueError) as err:
        log.error("evaluate: %s", err)
        return 2
    (out / REPORT).write_text(json.dumps(report, indent=1))
    log.info("evaluate: wrote %s in %.1f s", out / REPORT, report["timing_s"]["total"])
    return 0


def _protocols(protocol: str) -> tuple[str, ...]:
    if protocol == "both":
        return PROTOCOLS
    if protocol in PROTOCOLS:
        return (protocol,)
    raise EvaluationError(f"protocol {protocol!r}, expected one of {[*PROTOCOLS, 'both']}")


def _run(
    recordings: list[Path],
    protocol: str,
    model: Path | None,
    max_prior_s: float,
    compare_gaps: bool,
    sigma_mm: float | None,
    gap_fill: str | None,
    params: FeatureParams,
    seed: int,
    out: Path,
    n_jobs: int = -1,
    nested: bool = False,
    adapt: bool = False,
    joint_priors_s: tuple[float, ...] = (0.0,),
) -> dict[str, Any]:
    manifest: dict[str, Any] | None = None
    saved: dict[str, dict[str, Any]] = {}
    if model is not None:
        saved, params, manifest = load_models(Path(model))
    else:
        protocols = _protocols(protocol)
    t0 = time.perf_counter()
    dataset = load_dataset(recordings, params.rate_hz, n_jobs=n_jobs)
    load_s = time.perf_counter() - t0
    if model is None:
        params = replace(
            params, sigma_mm=resolve_sigma_mm(sigma_mm, dataset), gap_fill=resolve_gap_fill(gap_fill, dataset)
        )
    config = EvalConfig(params, max_prior_s, MODELS, seed=seed, n_jobs=n_jobs, joint_priors_s=joint_priors_s)
    report: dict[str, Any] = {
        "dataset": dataset.summary(),
        "features": params.as_kwargs(),
        "versions": library_versions(),
        "timing_s": {"load": round(load_s, 3)},
    }
    if model is not None:
        block, examples = evaluate_saved(dataset, saved, config)
        report["protocols"] = {"model": block}
        report["model"] = {"path": str(model), "training": (manifest or {}).get("training")}
    else:
        report["training"] = {"joint_priors_s": list(config.joint_priors_s)}
        gaps = GAP_FILLS if compare_gaps else ()
        evaluation = evaluate(dataset, protocols, config, gaps, nested=nested, adapt=adapt)
        report["protocols"] = evaluation.protocols
        if evaluation.adaptation is not None:
            report["adaptation"] = evaluation.adaptation
        if evaluation.nested is not None:
            report["nested"] = evaluation.nested
        examples = evaluation.examples
        if evaluation.gap_fill_comparison is not None:
            report["gap_fill_comparison"] = evaluation.gap_fill_comparison
    report["timing_s"]["evaluate"] = round(time.perf_counter() - t0 - load_s, 3)
    out.mkdir(parents=True, exist_ok=True)
    plot_accuracy(report, out, paper_points())
    plot_reliability(report, out)
    plot_profiles(examples, _labels(dataset), params.rate_hz, out)
    return report


def _labels(dataset: Dataset) -> dict[str, dict[int, tuple[list[str], int]]]:
    return {a: {i: (list(e.candidates), e.label) for i, e in enumerate(dataset.of(a))} for a in ACTIONS}


__all__ = ["evaluate_main", "train_main"]
