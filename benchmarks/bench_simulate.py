"""Batch simulation speed: session time simulated per second of wall time.

Runs ``blockcopy.simulate`` (the code behind ``blockcopy simulate``) on 4 participants × 1 trial, or
on the paper's whole study (16 × 3) with ``--full``, into a temporary directory, and prints the
wall time, the study time simulated and their ratio (the multiple of real time).

    .venv/bin/python benchmarks/bench_simulate.py [--full] [--workers N]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from blockcopy.simulate import TrialDone, base_config, run_study, study_jobs


def bench(participants: int, trials: int, workers: int) -> tuple[float, float, int]:
    """(wall s, study s, messages) of one simulated study."""
    done: list[TrialDone] = []
    with tempfile.TemporaryDirectory() as out:
        jobs = study_jobs(base_config(None), participants, trials, 0, False, Path(out))
        t0 = time.perf_counter()
        run_study(jobs, workers, done.append)
        wall_s = time.perf_counter() - t0
    return wall_s, sum(d.session_s for d in done), sum(d.messages for d in done)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="16 participants × 3 trials (the paper's study)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    participants, trials = (16, 3) if args.full else (4, 1)
    wall_s, study_s, messages = bench(participants, trials, args.workers)
    print(
        f"{participants} participants × {trials} trials: {study_s / 60:.1f} min of study time, "
        f"{messages:,} messages in {wall_s:.1f} s wall ({study_s / wall_s:.0f}× real time, "
        f"{args.workers} workers, load average {os.getloadavg()[0]:.1f})"
    )


if __name__ == "__main__":
    main()
