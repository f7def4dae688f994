"""Latency of the assistance loop, from a real session on loopback.

Runs a live session of ``configs/ci-assist.yaml`` (obey) at ``--time-scale`` (1 by default: real
time) for ``--seconds`` of session time, with a threshold and dwell of 0 so that the robot acts at
every change of the predicted candidate (many commands to measure), and prints from its recording:

- the loop's latency: from a gaze sample (its source ``t_ns``) to the robot's command based on it
  arriving in the game (``RobotTip.received_ns``: the game's session clock when its main loop took
  it in), in real ms, p50/p99/max: target p99 <= 20 ms at time scale 1. The actuator's own
  ``latency_ms`` (mechanical, configured) comes after this and is not part of it;
- the predictor's compute per gaze sample meanwhile (its budget: p99 <= 2 ms).

    .venv/bin/python benchmarks/bench_assist_loop.py [--seconds 60] [--time-scale 1] [--model DIR]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_predictor import blockcopy, percentiles, train  # the same session helpers

from runtime.messages import AssistCommand, IntentPrediction, RobotTip
from runtime.recording import read_messages


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seconds", type=float, default=60.0, help="session seconds to run")
    parser.add_argument("--time-scale", type=float, default=1.0)
    parser.add_argument("--model", type=Path)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        model = args.model or train(tmp)
        settings = {
            "roles.predictor.model": model,
            "session.time_scale": args.time_scale,
            "session.duration_s": args.seconds,
            "robot.assist.threshold": 0,
            "robot.assist.dwell_s": 0,
        }
        sets = [a for k, v in settings.items() for a in ("--set", f"{k}={v}")]
        blockcopy("run", "configs/ci-assist.yaml", "--out", str(tmp / "live"), "--no-view", *sets)
        (path,) = (tmp / "live").rglob("*.mcap")
        commands: dict[int, AssistCommand] = {}
        received: dict[int, int] = {}
        compute = []
        for rec in read_messages(path):
            m = rec.message
            if isinstance(m, AssistCommand) and m.target_id is not None:
                commands[m.seq] = m
            elif isinstance(m, RobotTip) and m.command_seq is not None and m.received_ns is not None:
                received.setdefault(m.command_seq, m.received_ns)
            elif isinstance(m, IntentPrediction):
                compute.append(m.compute_ns)
        loop = (
            np.array(
                [(received[s] - c.gaze_t_ns) for s, c in commands.items() if s in received and c.gaze_t_ns]
            )
            / 1e6
            / args.time_scale
        )
        print(
            f"session of {args.seconds:.0f} s at time scale {args.time_scale:g}: {len(commands)} commands, "
            f"{len(loop)} seen arriving in the game"
        )
        print(f"gaze sample -> command in the game, real ms: {percentiles(loop)}")
        compute_ms = np.array(compute) / 1e6
        print(f"predictor compute per gaze sample, ms: {percentiles(compute_ms)} (n={len(compute)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
