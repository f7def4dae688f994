"""The report's per-setup breakdown (used by :func:`predictor.evaluate.action_report`).

Recordings may say how gaze was recorded (GAIPAT's metadata ``setup``: ``remote`` or
``head_mounted``). Each action block ``A`` of the report then gets
``A["per_setup"] = {setup: {"accuracy": {model: [...]}, "chance", "chance_uniform", "n_episodes",
"low_chance": {"n_episodes", "chance", "accuracy"}}}``, from the same folds as the pooled figures
(models are not refitted per setup). Recordings without a setup give no ``per_setup``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from predictor.dataset import Dataset
from predictor.rows import RowSet


def _accuracy(correct: dict[str, NDArray[np.bool_]], mask: NDArray[np.bool_]) -> dict[str, list[float]]:
    return {n: (c[:, mask].mean(axis=1).round(6).tolist() if mask.any() else []) for n, c in correct.items()}


def per_setup(dataset: Dataset, rows: RowSet, correct: dict[str, NDArray[np.bool_]]) -> dict[str, Any] | None:
    """Accuracy per recording setup of ``rows``' episodes (None when no recording gives one)."""
    setups = np.array([dataset.setup(e) for e in rows.episodes])
    if not any(setups):
        return None
    low = np.array([e.low_chance for e in rows.episodes], dtype=bool)
    chance = np.array([e.chance for e in rows.episodes])
    uniform = np.array([e.uniform_chance for e in rows.episodes])
    out: dict[str, Any] = {}
    for setup in sorted(set(setups)):
        mask = setups == setup
        both = mask & low
        out[setup or "unknown"] = {
            "accuracy": _accuracy(correct, mask),
            "chance": float(chance[mask].mean()),
            "chance_uniform": float(uniform[mask].mean()),
            "n_episodes": int(mask.sum()),
            "low_chance": {
                "n_episodes": int(both.sum()),
                "chance": float(chance[both].mean()) if both.any() else None,
                "accuracy": _accuracy(correct, both),
            },
        }
    return out
