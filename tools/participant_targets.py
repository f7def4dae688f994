"""The simulated participant against its targets (issue 15), in one table.

    .venv/bin/python tools/participant_targets.py [--config configs/study-people.yaml]
                                                  [--work DIR] [--gaipat DIR]
                                                  [--trait NAME=VALUE ...] [--quick]

Simulates the paper's 16 x 3 study (seed 0) with the config's participant profile into ``--work``
(unless it is there already), evaluates it exactly as the paper does (5-fold CV over episodes,
the paper's SVM, its low-chance subsets), measures it with ``blockcopy stats``, and prints every
target beside the paper's figure (or, for the two gaze-at-the-grasp shares, GAIPAT's per setup,
from the imported subset in ``--work``). About 4 minutes on 2 cores for a new profile.

``--trait NAME=VALUE`` sets a trait for everyone on top of the config's profile (a profile that
``extends`` it is written into the work directory), for fitting; ``--quick`` evaluates only the
paper's protocol, to 3 s, without GAIPAT (about 2 minutes).
"""

from __future__ import annotations

import argparse
import json
import logging
import subprocess
import sys
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
#: The paper's figures (../shared/reference/paper_numbers.json, the same keys), for a clone without it.
PAPER_FALLBACK: dict[str, Any] = {
    "accuracy_vs_t_prior": {
        "pick": [[0.0, 0.8794], [0.5, 0.7236], [1.0, 0.5807]],
        "place": [[0.0, 0.9325], [1.5, 0.8006], [3.0, 0.6399]],
    },
    "per_object_accuracy": {"pick": 0.896, "place": 0.983},
    "timing_s": {"pick": {"mean": 3.61, "sd": 1.36}, "place": {"mean": 4.65, "sd": 1.34}},
}


def paper_figures() -> dict[str, Any]:
    from predictor.plots import PAPER_NUMBERS

    return json.loads(PAPER_NUMBERS.read_text()) if PAPER_NUMBERS.is_file() else PAPER_FALLBACK


RATE_HZ = 75.0


def blockcopy(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "blockcopy.cli", *args], cwd=REPO, check=True)


def at(block: dict[str, Any], model: str, t_s: float, low: bool = True) -> float:
    curve = (block["low_chance"] if low else block)["accuracy"][model]
    return float(curve[round(t_s * RATE_HZ)])


def stats(paths: list[Path]) -> dict[str, Any]:
    from predictor.stats.measures import measure, summarise

    return summarise(measure(paths))


def rows_for(study: Path, gaipat: Path | None, work: Path, quick: bool) -> list[tuple[str, str, str, str]]:
    from predictor.cli import evaluate_main

    out = work / "eval"
    done = (out / "report.json").is_file()
    protocol, max_prior_s = ("kfold5", 3.0) if quick else ("both", 4.0)
    if not done and evaluate_main([study], out, protocol, max_prior_s=max_prior_s, compare_gaps=False) != 0:
        raise SystemExit("evaluate failed")
    full = json.loads((out / "report.json").read_text())
    report = full["protocols"]["kfold5"]
    reference = paper_figures()
    curves = reference["accuracy_vs_t_prior"]
    rows: list[tuple[str, str, str, str]] = []

    def add(name: str, ours: float, target: float, unit: str = "%") -> None:
        k = 100 if unit == "%" else 1
        fmt = "{:.1f}" if unit == "%" else "{:.2f}"
        rows.append((name, fmt.format(k * ours), fmt.format(k * target), f"{k * (ours - target):+.2f}"))

    for action in ("pick", "place"):
        for t_s, paper in curves[action]:
            add(f"{action} SVM, low-chance, t_prior {t_s:g} s", at(report[action], "svm", t_s), paper)
    for action in ("pick", "place"):
        per_object = reference["per_object_accuracy"][action]
        add(f"{action} per-object accuracy", report[action]["per_object_accuracy"], per_object)
    s = stats([study])
    timing = reference["timing_s"]
    for action in ("pick", "place"):
        add(f"{action} episode mean (s)", s[f"{action}_s"]["mean"], timing[action]["mean"], "s")
        add(f"{action} episode SD (s)", s[f"{action}_s"]["sd"], timing[action]["sd"], "s")
    rows.append(("mismatch rate", f"{100 * s['mismatch_rate']:.1f}", "3.0 (profile)", ""))
    rows.append(
        ("final look before a pick, median (s)", f"{s['final_look_before_pick_s']['median']:.2f}", "~0.6", "")
    )
    rows.append(
        (
            "final look before a place, median (s)",
            f"{s['final_look_before_place_s']['median']:.2f}",
            "~1.25",
            "",
        )
    )
    grasp = [("simulated", report["pick"]["accuracy"]["nearest"][0], s["picks_final_look_from_0_5_s"])]
    if gaipat is not None:
        g_out = work / "eval-gaipat"
        if evaluate_main([gaipat], g_out, "participant", max_prior_s=0.0, compare_gaps=False) != 0:
            raise SystemExit("evaluate gaipat failed")
        g = json.loads((g_out / "report.json").read_text())["protocols"]["participant"]["pick"]
        grasp.append(
            ("GAIPAT, all", g["accuracy"]["nearest"][0], stats([gaipat])["picks_final_look_from_0_5_s"])
        )
        for setup, block in g.get("per_setup", {}).items():
            dirs = [d for d in gaipat.iterdir() if d.is_dir() and _setup_of(d) == setup]
            share = stats(dirs)["picks_final_look_from_0_5_s"] if dirs else float("nan")
            grasp.append((f"GAIPAT, {setup}", block["accuracy"]["nearest"][0], share))
    for who, nearest, early in grasp:
        rows.append(
            (f"picks whose nearest object at the grasp is the target ({who})", f"{100 * nearest:.1f}", "", "")
        )
        rows.append(
            (f"picks whose final look starts >= 0.5 s before the grasp ({who})", f"{100 * early:.1f}", "", "")
        )
    return rows


AT_S = (0.0, 0.5, 1.0, 1.5, 3.0)
#: No next_step: the block-copy game has no order of steps, and evaluate leaves it out.
MODELS = ("svm", "boost", "joint", "nearest", "dwell", "nearest_valid", "dwell_valid")


def accuracy_table(work: Path) -> None:
    """docs/predictor.md's table: every model, both protocols, all episodes and the low-chance ones."""
    full = json.loads((work / "eval" / "report.json").read_text())["protocols"]
    print(
        "\n| action | model | episodes | kfold5: " + " / ".join(f"{t:g} s" for t in AT_S) + " | participant |"
    )
    print("| --- | --- | --- | --- | --- |")
    for action in ("pick", "place"):
        for model in MODELS:
            for low in (False, True):
                cells = []
                for protocol in ("kfold5", "participant"):
                    b = full[protocol][action]
                    curve = (b["low_chance"] if low else b)["accuracy"][model]
                    cells.append(" / ".join(f"{100 * curve[round(t * RATE_HZ)]:.1f}" for t in AT_S))
                block = full["kfold5"][action]
                n = (block["low_chance"] if low else block)["n_episodes"]
                which = "low-chance" if low else "all"
                print(f"| {action} | {model} | {which} ({n}) | {cells[0]} | {cells[1]} |")
    for action in ("pick", "place"):
        b = full["kfold5"][action]
        left = [b["n_not_yet_known"][round(t * RATE_HZ)] for t in AT_S]
        cal = {m: (c["brier"], c["ece"]) for m, c in b.get("calibration", {}).items()}
        low_chance = 100 * b["low_chance"]["chance"]
        print(
            f"\n{action}: chance {100 * b['chance']:.1f} % (low-chance {low_chance:.1f} %);"
            f" windows not yet known (before the pick) at {', '.join(f'{t:g}' for t in AT_S)} s: {left};"
            f" target not a candidate: {b['n_target_not_candidate']}; calibration (Brier, ECE) {cal};"
            f" anticipation {b['anticipation_s']}"
        )


def _setup_of(participant_dir: Path) -> str | None:
    from runtime.recording import find_recordings, read_session_metadata

    files = find_recordings([participant_dir])
    return read_session_metadata(files[0], required=False).extra.get("setup") if files else None


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--config", type=Path, default=REPO / "configs" / "study-people.yaml")
    parser.add_argument("--work", type=Path, default=Path("/tmp/participant-targets"))
    parser.add_argument("--gaipat", type=Path, default=REPO.parent / "shared" / "data" / "gaipat")
    parser.add_argument("--trait", action="append", default=[], help="NAME=VALUE on top of the profile")
    parser.add_argument("--quick", action="store_true", help="kfold5 to 3 s only, no GAIPAT")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    work = args.work / (args.config.stem + "".join(f"+{t}" for t in sorted(args.trait)))
    if args.trait:
        args.config = with_traits(args.config, args.trait, work)
    work = work / fingerprint(args.config)  # a changed profile or config is simulated anew
    study = work / "study"
    if not study.is_dir():
        blockcopy(
            "simulate",
            "--participants",
            "16",
            "--trials",
            "3",
            "--seed",
            "0",
            "--out",
            str(study),
            "--config",
            str(args.config),
        )
    gaipat: Path | None = None
    if args.gaipat.is_dir() and not args.quick:
        gaipat = args.work / "gaipat"
        if not gaipat.is_dir():
            blockcopy("import", "gaipat", str(args.gaipat), "--out", str(gaipat))
    rows = rows_for(study, gaipat, work, args.quick)
    print(f"| target ({args.config.name}, 16 x 3, seed 0) | ours | paper / reference | difference |")
    print("| --- | --- | --- | --- |")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    if not args.quick:
        accuracy_table(work)
        margin_table(work)
    return 0


def margin_table(work: Path, model: str = "joint", up_to_s: float = 3.0) -> None:
    """Issue 16's simulated-study target: ``model`` minus the paper's SVM (points) at every t_prior
    from 0 to ``up_to_s``, participants held out, all episodes and the low-chance ones."""
    full = json.loads((work / "eval" / "report.json").read_text())["protocols"]["participant"]
    n = round(up_to_s * RATE_HZ) + 1
    print(f"\n| {model} - svm, participant, 0-{up_to_s:g} s | min (at) | mean | t_priors at or below |")
    print("| --- | --- | --- | --- |")
    for action in ("pick", "place"):
        for low in (False, True):
            acc = (full[action]["low_chance"] if low else full[action])["accuracy"]
            d = [100 * (acc[model][i] - acc["svm"][i]) for i in range(n)]
            worst = min(range(n), key=d.__getitem__)
            below = [i for i in range(n) if d[i] <= 0]
            first = f", from {below[0] / RATE_HZ:.2f} s" if below else ""
            which = "low-chance" if low else "all"
            print(
                f"| {action}, {which} | {d[worst]:+.1f} ({worst / RATE_HZ:.2f} s) | {sum(d) / n:+.1f} |"
                f" {len(below)} of {n}{first} |"
            )


def fingerprint(config: Path) -> str:
    """A short hash of the config and every profile it may draw on (bundled or its own)."""
    import hashlib

    import yaml

    from devices.participant.population import PROFILES_DIR

    h = hashlib.sha256(config.read_bytes())
    profile = Path(str(yaml.safe_load(config.read_text())["roles"]["participant"].get("profile", "")))
    for path in sorted(PROFILES_DIR.glob("*.yaml")) + ([profile] if profile.is_file() else []):
        h.update(path.read_bytes())
    return h.hexdigest()[:10]


def with_traits(config: Path, traits: list[str], work: Path) -> Path:
    """A copy of ``config`` whose participant profile extends its own with ``traits`` set."""
    import yaml

    from devices.participant.population import PROFILES_DIR, TRAITS

    data = yaml.safe_load(config.read_text())
    base = data["roles"]["participant"].get("profile", "default")
    base_path = PROFILES_DIR / f"{base}.yaml" if (PROFILES_DIR / f"{base}.yaml").is_file() else Path(base)
    sections: dict[str, dict[str, float]] = {}
    for item in traits:
        name, _, value = item.partition("=")
        if name not in TRAITS:
            raise SystemExit(f"--trait {item}: unknown trait, expected one of {sorted(TRAITS)}")
        sections.setdefault(TRAITS[name], {})[name] = float(value)
    work.mkdir(parents=True, exist_ok=True)
    profile = work / "profile.yaml"
    profile.write_text(yaml.safe_dump({"extends": str(base_path.resolve()), **sections}))
    data["roles"]["participant"]["profile"] = str(profile)
    out = work / "config.yaml"
    out.write_text(yaml.safe_dump(data))
    return out


if __name__ == "__main__":
    raise SystemExit(main())
