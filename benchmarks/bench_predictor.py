"""Live predictor latency, from a real session on loopback.

Trains a model on a small batch-simulated study (or takes ``--model``), runs a live session with
the predictor role at ``--time-scale`` (1 by default: real time) for ``--seconds`` of session
time, and prints from its recording:
- compute time per gaze sample (``IntentPrediction.compute_ns``), pick (4 candidates) and place
  (24 candidates), p50/p99/max — target p99 <= 2 ms; and the predictor thread's CPU time in the
  same computation (``cpu_ns``): where the two differ, the predictor waited for a core;
- latency from a gaze sample's source time to its intent's arrival at the recorder
  (``log_time - t_ns``, in real ms), p50/p99/max — target p99 <= 10 ms at time scale 1;
- the fraction of gaze samples that got a prediction, and the online/offline agreement.

    .venv/bin/python benchmarks/bench_predictor.py [--seconds 60] [--time-scale 1] [--model DIR]
        [--scorer joint|svm|boost]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from predictor.agreement import offline_agreement
from runtime.messages import IntentPrediction, ScreenGaze
from runtime.recording import read_messages

REPO = Path(__file__).resolve().parents[1]


def blockcopy(*args: str) -> None:
    env = dict(os.environ, SDL_VIDEODRIVER="dummy")
    subprocess.run(
        [sys.executable, "-m", "blockcopy.cli", *args],
        cwd=REPO,
        env=env,
        check=True,
        stdout=subprocess.DEVNULL,
    )


def train(tmp: Path) -> Path:
    blockcopy("simulate", "--participants", "4", "--trials", "1", "--seed", "3", "--out", str(tmp / "sim"))
    blockcopy("train", str(tmp / "sim"), "--out", str(tmp / "model"))
    return tmp / "model"


def percentiles(values: np.ndarray) -> str:
    p50, p99, top = np.percentile(values, [50, 99, 100])
    return f"p50 {p50:.3f}  p99 {p99:.3f}  max {top:.3f}"


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seconds", type=float, default=60.0, help="session seconds to run")
    parser.add_argument("--time-scale", type=float, default=1.0)
    parser.add_argument("--model", type=Path)
    parser.add_argument(
        "--scorer", choices=("svm", "boost", "joint"), default="joint", help="the model that scores live"
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        model = args.model or train(tmp)
        blockcopy(
            "run",
            "configs/ci-predictor.yaml",
            "--out",
            str(tmp / "live"),
            "--no-view",
            "--set",
            f"roles.predictor.model={model}",
            "--set",
            f"roles.predictor.scorer={args.scorer}",
            "--set",
            f"session.time_scale={args.time_scale}",
            "--set",
            f"session.duration_s={args.seconds}",
        )
        (path,) = (tmp / "live").rglob("*.mcap")
        intents, gaze = [], 0
        for rec in read_messages(path):
            if isinstance(rec.message, IntentPrediction):
                intents.append((rec.message, rec.log_time_ns))
            elif isinstance(rec.message, ScreenGaze):
                gaze += 1
        print(
            f"session of {args.seconds:.0f} s at time scale {args.time_scale:g}: {gaze} gaze samples, "
            f"{len(intents)} predictions ({len(intents) / max(gaze, 1):.1%})"
        )
        for action, n in (("pick", 4), ("place", 24)):
            ms = np.array([m.compute_ns for m, _ in intents if m.action == action]) / 1e6
            cpu = np.array([m.cpu_ns or 0 for m, _ in intents if m.action == action]) / 1e6
            if len(ms):
                what = f"compute per gaze sample, {action} ({n} candidates), ms"
                print(f"{what}: {percentiles(ms)}  (n={len(ms)})")
                print(f"  of which the predictor's CPU time, ms: {percentiles(cpu)}")
        latency = np.array([(log - m.t_ns) for m, log in intents]) / 1e6 / args.time_scale
        print(f"gaze source -> intent at the recorder, real ms: {percentiles(latency)}")
        agreement = offline_agreement(path, model, args.scorer)
        print(
            f"online vs offline predictions: {agreement.agree}/{agreement.same_action} agree "
            f"({agreement.agree / max(agreement.same_action, 1):.2%}) of {agreement.samples}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
