"""The live predictor's whole call per gaze sample, outside a session: a recording replayed into it.

``bench_predictor.py`` measures the call inside a live session, where the session's roles share the
cores; ``bench_online_scorer.py`` times the scoring step alone on random windows. Here a recorded
trial's game states and gaze samples are fed, in the recording's order, into a
:class:`~predictor.live.LivePredictor` (what the predictor role does with them, without the bus):
the rules' context, the distance rings, the rows and the model, on real windows with their gaps.
BLAS runs on one thread, as in the role. Prints, per model, the p50 and p99 of
``IntentPrediction.compute_ns`` (wall) and ``cpu_ns`` (the thread's CPU time) over the trial, after
one untimed pass over the same trial.

    .venv/bin/python benchmarks/bench_live_replay.py [MODEL_DIR RECORDING] [--models joint svm]

MODEL_DIR: a ``blockcopy train`` directory; RECORDING: a trial's ``.mcap``. Without them a small
study is simulated and trained on first (``bench_predictor.train``: 4 participants x 1 trial), and
its first trial is replayed.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench_predictor import train  # a sibling script: benchmarks/ is the script's path

from predictor.live import LivePredictor
from predictor.role import load_live_predictor
from runtime.messages import GameState, ScreenGaze
from runtime.recording import read_messages


def replay(predictor: LivePredictor, messages: list[GameState | ScreenGaze]) -> tuple[np.ndarray, np.ndarray]:
    """(wall ms, CPU ms) of each prediction made while ``messages`` are fed in."""
    wall, cpu = [], []
    for m in messages:
        if isinstance(m, GameState):
            predictor.on_state(m)
            continue
        p = predictor.on_gaze(m)
        if p is not None:
            wall.append(p.compute_ns)
            cpu.append(getattr(p, "cpu_ns", None) or p.compute_ns)  # older code has no cpu_ns
    return np.array(wall) / 1e6, np.array(cpu) / 1e6


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("model_dir", nargs="?", type=Path)
    parser.add_argument("recording", nargs="?", type=Path)
    parser.add_argument("--models", nargs="+", default=["joint", "svm"])
    args = parser.parse_args()
    if (args.model_dir is None) != (args.recording is None):
        parser.error("give both MODEL_DIR and RECORDING, or neither")
    with tempfile.TemporaryDirectory() as tmp:
        model_dir = args.model_dir or train(Path(tmp))
        recording = args.recording or min((Path(tmp) / "sim").rglob("*.mcap"))
        run(model_dir, recording, args.models)
    return 0


def run(model_dir: Path, recording: Path, models: list[str]) -> None:
    messages = [r.message for r in read_messages(recording) if isinstance(r.message, GameState | ScreenGaze)]
    with threadpool_limits(1):  # as the predictor role runs
        for model in models:
            replay(load_live_predictor(model_dir, model), messages)  # warm-up pass
            wall, cpu = replay(load_live_predictor(model_dir, model), messages)
            w50, w99 = np.percentile(wall, [50, 99])
            c50, c99 = np.percentile(cpu, [50, 99])
            print(
                f"{model:5s} {len(wall)} predictions: wall p50 {w50:.3f} p99 {w99:.3f} ms, "
                f"CPU p50 {c50:.3f} p99 {c99:.3f} ms"
            )


if __name__ == "__main__":
    raise SystemExit(main())
