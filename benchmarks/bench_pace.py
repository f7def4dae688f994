"""A simulated session beside CPU-bound neighbours, with the pace (runtime/pace.py) on and off.

Runs ``blockcopy run configs/ci.yaml`` at ``--scale`` with ``--trials`` trials beside ``--busy``
``while True: pass`` processes, ``--rounds`` times with ``session.adaptive_time_scale`` true and
false in turn (so both see the same machine), each with a ``--limit`` of real seconds. Prints per
run: the exit, the trials completed, the real seconds, the trials in which the participant made no
progress for its stall limit (its "no progress" warning, once a trial), and the pace's changes (how
many, the lowest scale); then the median real seconds per completed trial of each mode. A run over
its limit is stopped (SIGINT) and counted as such.

    .venv/bin/python benchmarks/bench_pace.py [--scale 20] [--trials 6] [--busy 4] [--rounds 2]
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CHANGE = re.compile(r"time scale ([\d.]+) -> ([\d.]+)")


@dataclass
class Run:
    adaptive: bool
    exit: str
    completed: int
    seconds: float
    stalled: int
    changes: int
    lowest: float

    def line(self, trials: int) -> str:
        return (
            f"  pace {'on ' if self.adaptive else 'off'}: exit {self.exit}, {self.completed}/{trials}"
            f" trials in {self.seconds:.1f} s, stalled trials {self.stalled},"
            f" {self.changes} changes of scale (lowest {self.lowest:g})"
        )


def run(scale: float, trials: int, busy: int, adaptive: bool, limit_s: float) -> Run:
    plan = "[" + ", ".join(f"{{name: pace{i}, seed: {500 + i}}}" for i in range(trials)) + "]"
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"}
    loops = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(busy)]
    try:
        with tempfile.TemporaryDirectory(prefix="bench-pace-") as out:
            args = [
                sys.executable,
                "-m",
                "blockcopy.cli",
                "run",
                "configs/ci.yaml",
                "--out",
                out,
                "--no-view",
            ]
            for setting in (
                f"session.time_scale={scale:g}",
                f"session.trials={plan}",
                f"session.adaptive_time_scale={str(adaptive).lower()}",
            ):
                args += ["--set", setting]
            start = time.monotonic()
            proc = subprocess.Popen(
                args, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
            )
            try:
                _, stderr = proc.communicate(timeout=limit_s)
                code = str(proc.returncode)
            except subprocess.TimeoutExpired:
                proc.send_signal(signal.SIGINT)
                _, stderr = proc.communicate()
                code = "over the limit"
            seconds = time.monotonic() - start
            completed = len(list(Path(out).rglob("*.mcap")))
            if code != "0":  # the last file of a stopped session is not a completed trial
                completed = max(0, completed - 1)
            stalled = sum(
                log.read_text().count("no progress for") for log in Path(out).rglob("participant.log")
            )
    finally:
        for loop in loops:
            loop.kill()
            loop.wait()
    scales = [float(b) for _, b in CHANGE.findall(stderr)]
    return Run(adaptive, code, completed, seconds, stalled, len(scales), min(scales, default=scale))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=float, default=20.0)
    parser.add_argument("--trials", type=int, default=6)
    parser.add_argument("--busy", type=int, default=4)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--limit", type=float, default=600.0, help="real seconds a run may take")
    args = parser.parse_args()
    print(f"time scale {args.scale:g}, {args.trials} trials, beside {args.busy} busy loops")
    per_trial: dict[bool, list[float]] = {True: [], False: []}
    for k in range(args.rounds):
        for adaptive in (True, False) if k % 2 == 0 else (False, True):
            r = run(args.scale, args.trials, args.busy, adaptive, args.limit)
            print(r.line(args.trials), flush=True)
            per_trial[adaptive].append(r.seconds / r.completed if r.completed else float("inf"))
    for adaptive in (True, False):
        median = statistics.median(per_trial[adaptive])
        print(f"pace {'on ' if adaptive else 'off'}: median {median:.1f} s a completed trial")
    return 0


if __name__ == "__main__":
    sys.exit(main())
