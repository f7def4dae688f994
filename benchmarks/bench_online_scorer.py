"""One live scoring call alone, outside a session: ``OnlineScorer.probabilities`` per model and action.

The live predictor makes this call at each gaze sample (75 Hz); ``bench_predictor.py`` measures it
inside a session, where the session's roles share the cores. Here the same call runs alone on fixed
random windows (seed 0), BLAS on one thread as in the predictor role: a pick of 4 stock pieces with
one matching cell each, a place among 24 cells. Prints p50 and p99 of ``--calls`` calls after
``--warmup`` calls, per model and action.

    .venv/bin/python benchmarks/bench_online_scorer.py [MODEL_DIR] [--calls 500] [--warmup 50]

MODEL_DIR: a ``blockcopy train`` directory holding svm and joint (``blockcopy simulate
--participants 4 --trials 2 --out S`` and ``blockcopy train S --out MODEL_DIR`` make one); without
it one is trained first on a small simulated study (``bench_predictor.train``).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench_predictor import train  # a sibling script: benchmarks/ is the script's path

from predictor.candidates import PickContext, PlaceContext
from predictor.dataset import Action
from predictor.models import FeatureParams
from predictor.online import OnlineScorer
from predictor.persist import load_models


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("model_dir", nargs="?", type=Path)
    parser.add_argument("--calls", type=int, default=500)
    parser.add_argument("--warmup", type=int, default=50)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        models, params, _ = load_models(args.model_dir or train(Path(tmp)))
    rng = np.random.default_rng(0)
    cells = tuple(f"cell/{i}" for i in range(24))
    place = PlaceContext(cells, tuple(i % 4 == 0 for i in range(24)), tuple(i % 3 == 0 for i in range(24)))
    pick = PickContext(tuple(f"stock/{i}" for i in range(4)), tuple((f"cell/{i}",) for i in range(4)))
    windows = {o: rng.uniform(0, 400, params.window) for o in (*cells, *pick.candidates)}
    with threadpool_limits(1):  # as the predictor role runs
        run(models, params, pick, place, windows, args.calls, args.warmup)
    return 0


def run(
    models: dict[str, dict[str, Any]],
    params: FeatureParams,
    pick: PickContext,
    place: PlaceContext,
    windows: dict[str, NDArray[np.float64]],
    calls: int,
    warmup: int,
) -> None:
    contexts: tuple[tuple[Action, PickContext | PlaceContext], ...] = (("pick", pick), ("place", place))
    for model in ("svm", "joint"):
        for action, context in contexts:
            scorer = OnlineScorer.from_models(models, params, action, model)
            for _ in range(warmup):
                scorer.probabilities(context, windows)
            ns = []
            for _ in range(calls):
                t0 = time.perf_counter_ns()
                scorer.probabilities(context, windows)
                ns.append(time.perf_counter_ns() - t0)
            p50, p99 = np.percentile(ns, [50, 99]) / 1e6
            n = len(context.candidates)
            print(f"{model:5s} {action:5s} ({n:2d} candidates): p50 {p50:.3f} ms  p99 {p99:.3f} ms")


if __name__ == "__main__":
    raise SystemExit(main())
