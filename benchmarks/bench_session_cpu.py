"""CPU each role of a simulated session uses, in cores, at a time scale.

Runs ``blockcopy run configs/ci.yaml`` (three trials, offscreen, no live view) at ``--scale``,
waits ``--warmup`` real seconds (start-up and the first trial's start), then reads every role
process's CPU time (all its threads, from ``/proc``) over ``--seconds`` and prints each role's
share of one core and the total, then stops the session. A machine of N cores has N to give:
a session whose total comes near that, or a role near its fair share beside other load, falls
behind its clock. Linux only.

    .venv/bin/python benchmarks/bench_session_cpu.py [--scale 20] [--seconds 10] [--warmup 15]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TICKS = os.sysconf("SC_CLK_TCK")


def role_cpu_ticks(out_dir: str) -> dict[str, int]:
    """Role name → CPU ticks (user + system, all threads) of this session's role processes."""
    ticks: dict[str, int] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
            if b"runtime.role" not in argv or not any(out_dir.encode() in a for a in argv):
                continue
            role = argv[argv.index(b"runtime.role") + 1].decode()
            stat = (entry / "stat").read_text()
        except (OSError, ValueError, IndexError):
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        ticks[role] = ticks.get(role, 0) + int(fields[11]) + int(fields[12])
    return ticks


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=float, default=20.0)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--warmup", type=float, default=15.0)
    args = parser.parse_args()
    trials = "[" + ", ".join(f"{{name: cpu{i}, seed: {500 + i}}}" for i in range(3)) + "]"
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"}
    with tempfile.TemporaryDirectory(prefix="bench-cpu-") as out:
        scale, plan = f"session.time_scale={args.scale:g}", f"session.trials={trials}"
        launcher = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "blockcopy.cli",
                "run",
                "configs/ci.yaml",
                "--out",
                out,
                "--no-view",
                "--set",
                scale,
                "--set",
                plan,
            ],
            cwd=ROOT,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            time.sleep(args.warmup)
            before, t0 = role_cpu_ticks(out), time.monotonic()
            time.sleep(args.seconds)
            after, t1 = role_cpu_ticks(out), time.monotonic()
            if launcher.poll() is not None:
                print("the session ended before the measurement did: lower --warmup or --seconds")
                return 1
        finally:
            if launcher.poll() is None:
                launcher.send_signal(signal.SIGINT)
            try:
                launcher.wait(timeout=60)
            except subprocess.TimeoutExpired:
                launcher.kill()
                launcher.wait()
    cores = {r: (after[r] - before[r]) / TICKS / (t1 - t0) for r in after if r in before}
    print(f"time scale {args.scale:g}, {t1 - t0:.1f} s, CPU in cores per role:")
    for role, c in sorted(cores.items(), key=lambda rc: -rc[1]):
        print(f"  {role:12s} {c:.3f}")
    print(f"  {'total':12s} {sum(cores.values()):.3f} (of {os.cpu_count()} cores)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
