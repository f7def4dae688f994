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


def accuracy_curves(
    correct: dict[str, NDArray[np.bool_]], scored: NDArray[np.bool_], mask: NDArray[np.bool_] | None = None
) -> dict[str, list[float | None]]:
    """Per model, the accuracy at each shift over the episodes in ``mask`` (default all) whose window
    at that shift is ``scored`` (:meth:`~predictor.rows.RowSet.scored`); None at a shift where none is."""
    m = scored if mask is None else scored & mask[None, :]
    if not m.any():
        return {n: [] for n in correct}
    n = m.sum(axis=1)
    return {name: _ratios((c & m).sum(axis=1), n) for name, c in correct.items()}


def _ratios(hits: NDArray[np.int64], n: NDArray[np.int64]) -> list[float | None]:
    return [round(int(k) / int(d), 6) if d else None for k, d in zip(hits, n, strict=True)]


def per_setup(dataset: Dataset, rows: RowSet, correct: dict[str, NDArray[np.bool_]]) -> dict[str, Any] | None:
    """Accuracy per recording setup of ``rows``' episodes (None when no recording gives one)."""
    setups = np.array([dataset.setup(e) for e in rows.episodes])
    if not any(setups):
        return None
    low = np.array([e.low_chance for e in rows.episodes], dtype=bool)
    scored = rows.scored(next(iter(correct.values())).shape[0])
    chance = np.array([e.chance for e in rows.episodes])
    uniform = np.array([e.uniform_chance for e in rows.episodes])
    out: dict[str, Any] = {}
    for setup in sorted(set(setups)):
        mask = setups == setup
        both = mask & low
        out[setup or "unknown"] = {
            "accuracy": accuracy_curves(correct, scored, mask),
            "chance": float(chance[mask].mean()),
            "chance_uniform": float(uniform[mask].mean()),
            "n_episodes": int(mask.sum()),
            "low_chance": {
                "n_episodes": int(both.sum()),
                "chance": float(chance[both].mean()) if both.any() else None,
                "accuracy": accuracy_curves(correct, scored, both),
            },
        }
    return out
