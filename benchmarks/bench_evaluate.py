"""Time the whole evaluation of a 16 x 3 study, and the fast sweep against a naive per-window loop.

    .venv/bin/python benchmarks/bench_evaluate.py [RECORDINGS_DIR] [--out DIR]

Without RECORDINGS_DIR a synthetic study (tests/unit/predictor/predictor_synthetic.py) is written to
a temporary directory first (not timed).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent


def synthetic_study(root: Path) -> Path:
    sys.path.insert(0, str(REPO / "tests" / "unit" / "predictor"))
    from predictor_synthetic import write_study

    write_study(root, participants=16, trials=3, seed=0)
    return root


def naive_vs_fast(recordings: Path, n_episodes: int = 15) -> tuple[float, float]:
    """Seconds per (episode, shift) of the place SVM: sklearn per window, and the batched fast path."""
    from predictor.episodes import load_dataset
    from predictor.evaluate import score_sweep
    from predictor.models import FeatureParams, make_model
    from predictor.rows import build_rows

    ds = load_dataset([recordings])
    rows = build_rows(ds, "place", 300, 300)
    train = rows.rows_of(np.arange(n_episodes, len(rows.episodes)))
    test = rows.rows_of(np.arange(n_episodes))
    svm = make_model("svm", "place", FeatureParams()).fit(rows.X(0, train), rows.y[train])
    t0 = time.perf_counter()
    for shift in range(0, 301, 10):  # every 10th shift, per episode: what a naive loop does
        X = rows.X(shift, test)
        for e in range(n_episodes):
            svm.predict_proba(X[rows.episode[test] == e])
    naive = (time.perf_counter() - t0) / (31 * n_episodes)
    t0 = time.perf_counter()
    score_sweep(rows, test, {"svm": svm}, 301)
    fast = (time.perf_counter() - t0) / (301 * n_episodes)
    return naive, fast


def main(recordings: Path | None, out: Path) -> int:
    from predictor.cli import evaluate_main

    with tempfile.TemporaryDirectory() as tmp:
        root = recordings or synthetic_study(Path(tmp) / "study")
        t0 = time.perf_counter()
        status = evaluate_main([root], out, "both", None)
        total = time.perf_counter() - t0
        report = json.loads((out / "report.json").read_text())
        print(f"whole evaluation (both protocols, 301 shifts, all models, gap comparison): {total:.1f} s")
        print("timing_s:", json.dumps(report["timing_s"]))
        for p, by_action in report["protocols"].items():
            for a, block in by_action.items():
                t = block["timing_s"]
                print(f"  {p:11s} {a:5s} fit {t['fit']:6.1f} s  score {t['score']:6.1f} s")
        naive, fast = naive_vs_fast(root)
        print(
            f"place SVM per (episode, shift): naive {naive * 1e3:.2f} ms, fast {fast * 1e3:.3f} ms, "
            f"speed-up {naive / fast:.0f}x"
        )
    return status


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recordings", nargs="?", type=Path)
    parser.add_argument("--out", type=Path, default=Path(tempfile.gettempdir()) / "bench_evaluate")
    args = parser.parse_args()
    sys.exit(main(args.recordings, args.out))
