"""What an evaluation runs (:class:`EvalConfig`) and what a sweep gives (:class:`SweepResult`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from predictor.errors import EvaluationError
from predictor.models import (
    MODELS,
    FeatureParams,
)

#: Feature values per batch of shifts (bounds memory to ~64 MB of float32 features per batch).
BATCH_FLOATS = 16_000_000
#: Below this many candidate rows the folds run in this process: starting worker processes (about
#: 2 s each) would cost more than they save. The 16 x 3 study has 2,988 pick and 21,888 place rows.
PARALLEL_MIN_ROWS = 2_000
#: Where the restricted SVM is also scored on every candidate, to measure what the restriction changes.
RESTRICTION_CHECK_S = (0.0, 1.0, 2.0, 3.0, 4.0)
#: Episodes per fold whose prediction profiles are kept for plotting.
N_EXAMPLES = 1


@dataclass(frozen=True)
class EvalConfig:
    """What to evaluate: feature parameters, the sweep's extent, the models, the seed."""

    features: FeatureParams = field(default_factory=FeatureParams)
    max_prior_s: float = 4.0
    models: tuple[str, ...] = MODELS
    n_folds: int = 5
    seed: int = 0
    #: At t_prior > 0, score the SVM only on candidates that can be chosen (see docs/predictor.md).
    restrict_svm: bool = False
    #: Worker processes for the folds (joblib's convention: -1 = one per core).
    n_jobs: int = -1
    #: The folds go to worker processes only when a cross-validation has this many candidate rows.
    parallel_min_rows: int = PARALLEL_MIN_ROWS
    #: Non-empty: each model's feature parameters are chosen from these inside each training fold
    #: (:mod:`predictor.evaluate.select`); empty: every model uses ``features``.
    feature_grid: tuple[FeatureParams, ...] = ()
    #: The t_priors (s) whose windows the joint model is trained on (:meth:`RowSet.at_shifts`);
    #: ``(0.0,)``: at the action only, as every other model and the paper's SVM.
    joint_priors_s: tuple[float, ...] = (0.0,)

    def __post_init__(self) -> None:
        unknown = [m for m in self.models if m not in MODELS]
        if unknown:
            raise EvaluationError(f"unknown models {unknown}, expected some of {list(MODELS)}")
        if not 0 <= self.max_prior_s <= 60:
            raise EvaluationError(f"max_prior_s {self.max_prior_s!r}, expected 0..60")
        if not self.joint_priors_s or not all(0 <= p <= self.max_prior_s for p in self.joint_priors_s):
            raise EvaluationError(
                f"joint_priors_s {list(self.joint_priors_s)}, "
                f"expected one or more t_priors in 0..{self.max_prior_s}"
            )
        if self.parallel_min_rows < 0:
            raise EvaluationError(f"parallel_min_rows {self.parallel_min_rows!r}, expected >= 0")

    @property
    def max_shift(self) -> int:
        return round(self.max_prior_s * self.features.rate_hz)

    @property
    def joint_shifts(self) -> tuple[int, ...]:
        """:attr:`joint_priors_s` in samples, each once, in order."""
        return tuple(dict.fromkeys(round(p * self.features.rate_hz) for p in self.joint_priors_s))


@dataclass
class SweepResult:
    """Per model, a (shifts, episodes) array of correct predictions; per-object accuracy at shift 0."""

    correct: dict[str, NDArray[np.bool_]]
    object_correct: NDArray[np.bool_]
    fit_s: float = 0.0
    score_s: float = 0.0
    #: Example prediction profiles: episode index -> (shifts, candidates) SVM (or first model) scores.
    examples: dict[int, NDArray[np.float64]] = field(default_factory=dict)
    #: The restricted SVM against the full one at ``RESTRICTION_CHECK_S`` (None: not restricted).
    restriction: Restriction | None = None
    #: With a ``feature_grid``: per fold, what each model's inner cross-validation chose.
    selections: list[dict[str, Any]] = field(default_factory=list)
    #: Per learned model, each episode's (confidence, Brier score) at t_prior = 0, held out.
    calibration: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = field(default_factory=dict)


@dataclass
class Restriction:
    """Counts at each checked shift: episodes, equal argmax, correct with all candidates scored,
    correct with only the valid ones scored."""

    shifts: list[int]
    n: NDArray[np.int64]
    agree: NDArray[np.int64]
    correct_full: NDArray[np.int64]
    correct_restricted: NDArray[np.int64]

    @classmethod
    def empty(cls, shifts: list[int]) -> Restriction:
        return cls(shifts, *(np.zeros(len(shifts), dtype=np.int64) for _ in range(4)))

    def add(self, other: Restriction) -> None:
        for name in ("n", "agree", "correct_full", "correct_restricted"):
            getattr(self, name)[:] += getattr(other, name)

    def report(self, rate_hz: float) -> dict[str, Any]:
        n = np.maximum(self.n, 1)
        return {
            "enabled": True,
            "t_prior_s": [round(s / rate_hz, 6) for s in self.shifts],
            "agreement": (self.agree / n).round(6).tolist(),
            "accuracy_full": (self.correct_full / n).round(6).tolist(),
            "accuracy_restricted": (self.correct_restricted / n).round(6).tolist(),
        }
