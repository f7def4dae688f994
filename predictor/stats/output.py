"""The statistics as a table and as histograms."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from predictor.stats.measures import Measures


def table(stats: dict[str, Any]) -> Any:
    from rich.table import Table

    table = Table(title=f"{stats['trials']} trials, {stats['participants']} participants")
    table.add_column("statistic")
    table.add_column("value", justify="right")
    for name in ("pick_s", "place_s"):
        s = stats[name]
        table.add_row(f"{name[:-2]} episode (s)", f"{s['mean']:.2f} ± {s['sd']:.2f} (n={s['n']})")
    table.add_row("mismatch rate", f"{stats['mismatch_rate']:.1%}")
    f = stats["fixation_ms"]
    table.add_row(
        "fixation (ms)", f"median {f['median']:.0f} (p10 {f['p10']:.0f}, p90 {f['p90']:.0f}, n={f['n']})"
    )
    for name, label in (
        ("final_look_before_pick_s", "final look before pick (s)"),
        ("final_look_before_place_s", "final look before place (s)"),
        ("first_destination_look_after_pick_s", "first destination look after pick (s)"),
    ):
        table.add_row(label, f"median {stats[name]['median']:.2f} (n={stats[name]['n']})")
    table.add_row("valid gaze", f"{stats['valid_gaze_fraction']:.1%}")
    table.add_row("short losses (< 0.5 s, blinks incl.) / min", f"{stats['short_losses_per_min']:.1f}")
    table.add_row("long losses (>= 0.5 s) / min", f"{stats['long_losses_per_min']:.2f}")
    return table


def write_plots(m: Measures, out: Path) -> list[Path]:
    """Histograms of the episode durations, fixations and looks as PNGs in ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from predictor.plots import save

    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, values, unit in (
        ("episodes", (m.pick_s, m.place_s), "s"),
        ("fixations", (m.fixation_ms,), "ms"),
        ("final_looks", (m.final_pick_s, m.final_place_s), "s"),
        ("first_destination_look", (m.first_dest_s,), "s"),
    ):
        fig, ax = plt.subplots(figsize=(6, 4))
        labels = {"episodes": ("pick", "place"), "final_looks": ("before pick", "before place")}.get(
            name, (name,)
        )
        for v, label in zip(values, labels, strict=True):
            ax.hist(v, bins=40, alpha=0.6, label=label)
        ax.set_xlabel(unit)
        ax.set_ylabel("count")
        ax.set_title(name.replace("_", " "))
        ax.legend()
        written.append(save(fig, out / f"{name}.png", dpi=100))
    return written
