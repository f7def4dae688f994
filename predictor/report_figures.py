"""Figures of ``blockcopy report``: one episode's prediction profile, and online accuracy vs t_prior.

Same look as :mod:`predictor.plots` (matplotlib, Agg backend): the chosen object thick in red, the
action at 0, t_prior running from the left (far before the action) to 0, the paper's points as stars.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from predictor.series import FloatArray

#: With more candidates than this (the 24 cells of a place), only the likely ones are drawn.
MAX_ALL_CANDIDATES = 8
#: ... namely those whose probability ever exceeds this, and the chosen object.
SHOWN_ABOVE = 0.1
#: Predictions further apart than this (s) are not joined by a line (e.g. the gripper closing).
GAP_S = 0.2
CHOSEN_COLOR = "C3"
OTHER_COLORS = tuple(f"C{i}" for i in (0, 1, 2, 4, 5, 6, 7, 8, 9))
DPI = 100


def shown_candidates(ids: Sequence[str], probabilities: FloatArray, chosen_id: str) -> list[int]:
    """Columns to draw: all of few candidates, else those above :data:`SHOWN_ABOVE` and the chosen."""
    if len(ids) <= MAX_ALL_CANDIDATES:
        return list(range(len(ids)))
    peak = np.nan_to_num(probabilities, nan=0.0).max(axis=0) if len(probabilities) else np.zeros(len(ids))
    return [j for j, oid in enumerate(ids) if peak[j] > SHOWN_ABOVE or oid == chosen_id]


def _break_gaps(t_s: FloatArray, probabilities: FloatArray) -> tuple[FloatArray, FloatArray]:
    """A NaN row after every gap longer than :data:`GAP_S`, so the line stops there."""
    gaps = np.flatnonzero(np.diff(t_s) > GAP_S) + 1
    t = np.insert(t_s, gaps, t_s[gaps - 1] + GAP_S / 2)
    return t, np.insert(probabilities, gaps, np.nan, axis=0)


def plot_profile(
    t_s: FloatArray,
    ids: Sequence[str],
    probabilities: FloatArray,
    chosen_id: str,
    start_s: float,
    title: str,
    path: Path,
) -> None:
    """Each candidate's probability (``probabilities``: prediction x candidate, NaN where a
    candidate is missing) against the time relative to the action (``t_s`` ≤ 0); the episode
    started at ``start_s`` (< 0)."""
    fig, ax = plt.subplots(figsize=(8, 3.6))
    if len(t_s):
        t, p = _break_gaps(t_s, probabilities)
        others = iter(OTHER_COLORS * (len(ids) // len(OTHER_COLORS) + 1))
        for j in shown_candidates(ids, probabilities, chosen_id):
            chosen = ids[j] == chosen_id
            ax.plot(
                t,
                p[:, j],
                drawstyle="steps-post",
                lw=2.6 if chosen else 1.0,
                alpha=1.0 if chosen else 0.75,
                color=CHOSEN_COLOR if chosen else next(others),
                label=f"{ids[j]} (chosen)" if chosen else ids[j],
                zorder=3 if chosen else 2,
            )
        ax.legend(fontsize=7, loc="best", ncol=2)
    else:
        ax.text(0.5, 0.5, "no online prediction in this episode", ha="center", transform=ax.transAxes)
    ax.axvline(0, color="black", lw=1.2)
    ax.axvline(start_s, color="grey", lw=1, ls="--")
    ax.annotate("start", (start_s, 0.0), xytext=(3, 3), textcoords="offset points", va="bottom", color="grey")
    ax.annotate("action", (0, 1.0), xytext=(-3, -3), textcoords="offset points", ha="right", va="top")
    ax.set(
        title=title,
        xlabel="time relative to the action (s)",
        ylabel="P(chosen)",
        ylim=(-0.02, 1.02),
        xlim=(min(float(t_s.min()) if len(t_s) else start_s, start_s, -0.5) - 0.1, 0.1),
    )
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def plot_accuracy(
    t_prior_s: FloatArray,
    accuracy: Mapping[str, Sequence[float | None]],
    chance: Mapping[str, float | None],
    episodes: Mapping[str, int],
    paper: Mapping[str, list[list[float]]],
    path: Path,
) -> None:
    """Online accuracy against t_prior, pick and place side by side, with chance and the paper's."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for ax, action in zip(axes, ("pick", "place"), strict=True):
        values = np.array([np.nan if a is None else a for a in accuracy.get(action, [])], dtype=float)
        if values.size:
            ax.plot(t_prior_s, values, color="C0", label="online (this trial)")
        level = chance.get(action)
        if level is not None:
            ax.axhline(level, color="grey", ls=":", label="chance")
        if action in paper:
            pts = np.asarray(paper[action])
            ax.plot(pts[:, 0], pts[:, 1], "k*", ms=12, label="paper (low-chance)")
        ax.set(
            title=f"{action} ({episodes.get(action, 0)} episodes)",
            xlabel="t_prior (s)",
            xlim=(float(t_prior_s.max()), 0),
            ylim=(0, 1.02),
        )
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="lower left")
    axes[0].set_ylabel("accuracy")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
