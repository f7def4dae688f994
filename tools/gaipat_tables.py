"""Every figure of docs/gaipat.md's "Feature parameters", "Results" and "Generalisation" sections.

    .venv/bin/python tools/gaipat_tables.py [--gaipat DIR] [--work DIR]

Imports GAIPAT (``--gaipat``, default ../shared/data/gaipat) and simulates the 16 x 3 study (seed 0)
into ``--work`` unless they are there already, then runs the evaluations and trainings the
sections describe and prints their tables in markdown. About 6 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import logging
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
MODELS = ("svm", "boost", "joint", "nearest", "dwell", "nearest_valid", "dwell_valid", "next_step")
BASELINES = ("nearest", "dwell", "nearest_valid", "dwell_valid", "next_step")
AT = (0, 37, 75)  # t_prior 0, 0.49 and 1 s: samples at 75 Hz
SETUPS = (("head_mounted", "head-mounted"), ("remote", "remote"))


def blockcopy(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "blockcopy.cli", *args], cwd=REPO, check=True)


def evaluate(recordings: Path, out: Path, **kw: Any) -> dict[str, Any]:
    from predictor.cli import evaluate_main

    kw.setdefault("compare_gaps", False)
    if evaluate_main([recordings], out, kw.pop("protocol", "participant"), kw.pop("model", None), **kw) != 0:
        raise SystemExit(f"evaluate {recordings} failed")
    report: dict[str, Any] = json.loads((out / "report.json").read_text())
    return report


def train(recordings: Path, out: Path, **kw: Any) -> None:
    from predictor.cli import train_main

    if train_main([recordings], out, **kw) != 0:
        raise SystemExit(f"train {recordings} failed")


def pct(values: list[float], at: tuple[int, ...] = AT) -> str:
    return " / ".join(f"{100 * values[i]:.1f}" for i in at)


def block(report: dict[str, Any], action: str) -> dict[str, Any]:
    by_action: dict[str, Any] = next(iter(report["protocols"].values()))
    return dict(by_action[action])


def sigma_table(gaipat: Path, work: Path) -> None:
    print("| σ, gaps | " + " | ".join(MODELS) + " |\n|" + " --- |" * (len(MODELS) + 1))
    grid = [(s, "hold", 4.0) for s in (20, 32, 45, 60)] + [(s, "zero", 4.0) for s in (20, 32, 45, 60)]
    for sigma, fill, window in [*grid, (32, "hold", 2.0)]:
        name = f"{sigma} mm, {fill}" + (f", {window:g} s window" if window != 4.0 else "")
        r = evaluate(
            gaipat,
            work / f"sigma-{sigma}-{fill}-{window:g}",
            max_prior_s=0.0,
            sigma_mm=sigma,
            gap_fill=fill,
            window_s=window,
        )
        a = block(r, "pick")
        cells = []
        for m in MODELS:
            cell = f"{100 * a['accuracy'][m][0]:.1f}"
            if fill == "zero" and m in ("boost", "dwell"):
                setups = [100 * a["per_setup"][s]["accuracy"][m][0] for s, _ in SETUPS]
                cell += f" ({setups[0]:.1f} / {setups[1]:.1f})"
            cells.append(cell)
        print(f"| {name} | " + " | ".join(cells) + " |")


def results_tables(report: dict[str, Any], nested: bool = False) -> None:
    for action in ("pick", "place"):
        a = report["nested"]["participant"][action] if nested else block(report, action)
        rows = [("all", a)]
        rows += [(label, a["per_setup"][s]) for s, label in SETUPS]
        rows.append(("low-chance", a["low_chance"]))
        print(f"\n| {action} | n | chance | " + " | ".join(MODELS) + " |")
        print("|" + " --- |" * (len(MODELS) + 3))
        for label, b in rows:
            cells = " | ".join(pct(b["accuracy"][m]) for m in MODELS)
            print(f"| {label} | {b['n_episodes']} | {100 * b['chance']:.1f} | {cells} |")
    if nested:
        for action in ("pick", "place"):
            folds = report["nested"]["participant"][action]["feature_selection"]["per_fold"]
            chosen = {
                m: [f"{f[m]['sigma_mm']:g}/{f[m]['gap_fill']}" for f in folds]
                for m in ("svm", "boost", "dwell")
            }
            print(
                f"\n{action}: chosen per fold (σ mm / gaps): "
                + "; ".join(f"{m} {', '.join(v)}" for m, v in chosen.items())
            )
        return
    print("\nMargin over the best baseline (next_step among them), t_prior 0..1 s (76 points), min / mean:\n")
    print("| | pick joint | pick boost | pick svm | place joint | place boost | place svm |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for setup, label in ((None, "all"), *SETUPS):
        cells = []
        for action in ("pick", "place"):
            a = block(report, action)
            acc = a["accuracy"] if setup is None else a["per_setup"][setup]["accuracy"]
            for m in ("joint", "boost", "svm"):
                d = [100 * (acc[m][i] - max(acc[b][i] for b in BASELINES)) for i in range(76)]
                cells.append(f"{min(d):+.1f} / {sum(d) / len(d):+.1f}")
        print(f"| {label} | " + " | ".join(cells) + " |")


def generalisation(gaipat: Path, sim: Path, work: Path, gaipat_report: dict[str, Any]) -> None:
    train(sim, work / "m_sim")
    train(sim, work / "m_sim32", sigma_mm=32.0, gap_fill="zero")
    train(gaipat, work / "m_gaipat")
    sim_sim = evaluate(sim, work / "x_sim_sim", max_prior_s=1.0)
    rows = [
        ("simulated → simulated (participants held out)", "60, hold", sim_sim),
        (
            "simulated → GAIPAT",
            "60, hold",
            evaluate(gaipat, work / "x_sim_gaipat", model=work / "m_sim", max_prior_s=1.0),
        ),
        (
            "simulated → GAIPAT",
            "32, zero",
            evaluate(gaipat, work / "x_sim32_gaipat", model=work / "m_sim32", max_prior_s=1.0),
        ),
        ("GAIPAT → GAIPAT (participants held out)", "32, zero", gaipat_report),
        (
            "GAIPAT → simulated",
            "32, zero",
            evaluate(sim, work / "x_gaipat_sim", model=work / "m_gaipat", max_prior_s=1.0),
        ),
    ]
    print("\n| trained on → tested on | σ, gaps | pick svm | pick boost | place svm | place boost |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, params, r in rows:
        cells = [pct(block(r, a)["accuracy"][m]) for a in ("pick", "place") for m in ("svm", "boost")]
        print(f"| {name} | {params} | " + " | ".join(cells) + " |")
    g60 = block(rows[1][2], "pick")["accuracy"]["dwell"]
    gp, sp, sl = (block(gaipat_report, "pick"), block(sim_sim, "pick"), block(sim_sim, "place"))
    print(
        f"\nBaselines: GAIPAT picks nearest {pct(gp['accuracy']['nearest'])}, dwell "
        f"{pct(gp['accuracy']['dwell'])} (dwell with σ 60: {pct(g60)}); simulated picks nearest "
        f"{pct(sp['accuracy']['nearest'])}, dwell {pct(sp['accuracy']['dwell'])}; simulated places "
        f"nearest {pct(sl['accuracy']['nearest'])}, dwell {pct(sl['accuracy']['dwell'])}."
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gaipat", type=Path, default=REPO.parent / "shared" / "data" / "gaipat")
    parser.add_argument("--work", type=Path, default=Path("/tmp/gaipat-tables"))
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    t0 = time.perf_counter()
    gaipat, sim = args.work / "gaipat", args.work / "sim16"
    if not gaipat.exists():
        blockcopy("import", "gaipat", str(args.gaipat), "--out", str(gaipat))
    if not sim.exists():
        blockcopy("simulate", "--participants", "16", "--trials", "3", "--seed", "0", "--out", str(sim))
    print("## Feature parameters: pick accuracy at t_prior = 0, participants held out\n")
    sigma_table(gaipat, args.work)
    print("\n## Results: participants held out, σ 32 mm, gaps zero; t_prior 0 / 0.49 / 1 s")
    t1 = time.perf_counter()
    report = evaluate(gaipat, args.work / "geval", max_prior_s=1.0)
    print(f"(evaluation: {time.perf_counter() - t1:.1f} s)")
    results_tables(report)
    print("\n## Results with σ and gaps chosen inside each training fold (nested); t_prior 0 / 0.49 / 1 s")
    t1 = time.perf_counter()
    nested = evaluate(gaipat, args.work / "geval-nested", max_prior_s=1.0, nested=True)
    print(f"(evaluation, both: {time.perf_counter() - t1:.1f} s)")
    results_tables(nested, nested=True)
    print("\n## Generalisation: t_prior 0 / 0.49 / 1 s")
    generalisation(gaipat, sim, args.work, report)
    print(f"\n(all: {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(REPO))
    raise SystemExit(main())
