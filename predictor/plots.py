"""Figures of a report: accuracy against t_prior, and example prediction profiles (matplotlib, Agg)."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

log = logging.getLogger(__name__)
MAX_PROFILES = 3  # per action

PAPER_NUMBERS = Path(__file__).resolve().parent.parent.parent / "shared" / "reference" / "paper_numbers.json"


def paper_points(path: Path = PAPER_NUMBERS) -> dict[str, list[list[float]]]:
    """The paper's (t_prior s, accuracy) points per action; empty when the file is absent."""
    try:
        data = json.loads(path.read_text())
        return {a: list(v) for a, v in data["accuracy_vs_t_prior"].items()}
    except (OSError, ValueError, KeyError) as err:
        log.info("no paper reference points (%s): plotting without", err)
        return {}


def plot_accuracy(report: dict[str, Any], out: Path, paper: dict[str, list[list[float]]]) -> list[Path]:
    """One figure per protocol: accuracy vs t_prior for pick and place, all models, chance, paper."""
    paths = []
    for protocol, by_action in report["protocols"].items():
        fig, axes = plt.subplots(1, 2, figsize=(13.5, 4.5), sharey=True)
        for ax, action in zip(axes, ("pick", "place"), strict=True):
            block = by_action.get(action)
            if block is None:
                continue
            t = np.asarray(block["t_prior_s"])
            for i, (name, acc) in enumerate(block["accuracy"].items()):
                (line,) = ax.plot(t, acc, label=f"{name} (all)", color=f"C{i}")
                low = block.get("low_chance", {}).get("accuracy", {}).get(name)
                if low:
                    ax.plot(t, low, ls="--", color=line.get_color(), label=f"{name} (low-chance)")
            ax.axhline(block["chance"], color="grey", ls=":", label="chance (all)")
            low_chance = block.get("low_chance", {}).get("chance")
            if low_chance:
                ax.axhline(low_chance, color="black", ls=":", label="chance (low-chance)")
            if action in paper:
                pts = np.asarray(paper[action])
                ax.plot(pts[:, 0], pts[:, 1], "k*", ms=12, label="paper (low-chance)")
            ax.set(
                title=f"{protocol}: {action} ({block['n_episodes']} episodes)",
                xlabel="t_prior (s)",
                xlim=(t.max() if len(t) and t.max() > 0 else 1, 0),
                ylim=(0, 1.02),
            )
            ax.grid(alpha=0.3)
        axes[0].set_ylabel("accuracy")
        axes[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))  # outside: hides no curve
        paths.append(save(fig, out / f"accuracy_{protocol}.png"))
    return paths


def save(fig: Any, path: Path, dpi: int = 110) -> Path:
    """Lay ``fig`` out, write it to ``path`` and close it."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def plot_reliability(report: dict[str, Any], out: Path) -> list[Path]:
    """One reliability diagram per protocol: the learned models' confidence in their predicted
    candidate against how often it is right (t_prior = 0, held out), pick and place."""
    paths = []
    for protocol, by_action in report["protocols"].items():
        if not any("calibration" in block for block in by_action.values()):
            continue
        fig, axes = plt.subplots(1, 2, figsize=(10, 4.5), sharey=True)
        for ax, action in zip(axes, ("pick", "place"), strict=True):
            ax.plot([0, 1], [0, 1], color="grey", ls=":", label="calibrated")
            for i, (name, cal) in enumerate(by_action.get(action, {}).get("calibration", {}).items()):
                pts = cal["reliability"]
                ax.plot(
                    [b["confidence"] for b in pts],
                    [b["accuracy"] for b in pts],
                    "o-",
                    color=f"C{i}",
                    label=f"{name}: ECE {cal['ece']:.3f}, Brier {cal['brier']:.3f}",
                )
            ax.set(
                title=f"{protocol}: {action}", xlabel="confidence in the prediction", xlim=(0, 1), ylim=(0, 1)
            )
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="upper left")
        axes[0].set_ylabel("accuracy")
        paths.append(save(fig, out / f"reliability_{protocol}.png"))
    return paths


def plot_profiles(
    examples: dict[str, dict[int, Any]],
    labels: dict[str, dict[int, tuple[list[str], int]]],
    rate_hz: float,
    out: Path,
) -> Path | None:
    """Each example episode's candidate probabilities against time before the action (at 0)."""
    items = [(a, e, by_ep[e]) for a, by_ep in examples.items() for e in sorted(by_ep)[:MAX_PROFILES]]
    if not items:
        return None
    fig, axes = plt.subplots(len(items), 1, figsize=(8, 2.6 * len(items)), squeeze=False)
    for ax, (action, ep, prob) in zip(axes[:, 0], items, strict=True):
        names, label = labels[action][ep]
        t = -np.arange(prob.shape[0]) / rate_hz
        for j in range(prob.shape[1]):
            chosen = j == label
            ax.plot(
                t,
                prob[:, j],
                lw=2.2 if chosen else 0.8,
                color="C3" if chosen else None,
                alpha=1.0 if chosen else 0.6,
                label=f"{names[j]} (chosen)" if chosen else None,
            )
        ax.axvline(0, color="black", lw=1)
        ax.annotate(action, (0, 1.0), ha="right", va="top", fontsize=8)
        ax.set(
            title=f"{action} episode {ep}",
            xlabel="time relative to the action (s)",
            ylabel="P(chosen)",
            ylim=(-0.02, 1.02),
        )
        ax.legend(fontsize=7, loc="upper left")
    return save(fig, out / "profiles.png")
