"""Cross-validated evaluation: accuracy against t_prior for every model, the paper's subsets, the report.

Models are fitted on the windows ending at the action (t_prior = 0), as in the paper, and then
scored with the window moved back one sample at a time up to ``max_prior_s``.

Parts: :mod:`~predictor.evaluate.config` (what to evaluate, what a sweep gives),
:mod:`~predictor.evaluate.sweep` (fit at t_prior = 0, score shifted windows),
:mod:`~predictor.evaluate.folds` (cross-validation folds on worker processes),
:mod:`~predictor.evaluate.outcome` (the per-action report block) and :mod:`~predictor.evaluate.run`
(:func:`evaluate`, :func:`evaluate_saved`).
"""

from predictor.evaluate.config import (
    BATCH_FLOATS,
    PARALLEL_MIN_ROWS,
    EvalConfig,
    Restriction,
    SweepResult,
)
from predictor.evaluate.folds import CrossValidation, plan, run_all
from predictor.evaluate.outcome import action_report
from predictor.evaluate.run import Evaluation, evaluate, evaluate_saved
from predictor.evaluate.sweep import fit_models, score_sweep, training_set
from predictor.models import LEARNED

__all__ = [
    "BATCH_FLOATS",
    "LEARNED",
    "PARALLEL_MIN_ROWS",
    "CrossValidation",
    "EvalConfig",
    "Evaluation",
    "Restriction",
    "SweepResult",
    "action_report",
    "evaluate",
    "evaluate_saved",
    "fit_models",
    "plan",
    "run_all",
    "score_sweep",
    "training_set",
]
