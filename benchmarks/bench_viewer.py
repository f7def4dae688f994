"""What the live view costs a session: CPU with and without the ``viewer`` role.

Runs ``configs/ci.yaml`` for ``--seconds`` of session time (``session.duration_s``) at
``--time-scale``, alternately without and with the viewer (a Foxglove WebSocket client,
``tools/mcap-check/live-check.mjs``, subscribed to every channel for the whole session, as an
experimenter's Foxglove would be), ``--pairs`` times, and prints per run:

- the session's CPU seconds: every process ``blockcopy run`` started (launcher, router, roles),
  from ``wait4`` of the launcher (the client's own CPU is the Foxglove app's, not counted);
- the viewer process's own CPU seconds (``/proc/<pid>/stat``, sampled until it ends);

and the medians over the pairs of the CPU the viewer adds (with − without, in % of without) and
of the viewer's own share (% of the session without it). Target: <= 5 %.

    .venv/bin/python benchmarks/bench_viewer.py [--pairs 3] [--seconds 150] [--time-scale 10]
"""

from __future__ import annotations

import argparse
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TICKS = os.sysconf("SC_CLK_TCK")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def proc_cpu_s(pid: int) -> float | None:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / TICKS  # utime + stime


def viewer_pid(session_json: Path) -> int | None:
    out = subprocess.run(
        ["pgrep", "-f", f"runtime.role viewer {session_json}"], capture_output=True, text=True
    ).stdout.split()
    return int(out[0]) if len(out) == 1 else None


def run(viewer: bool, seconds: float, time_scale: float, out: Path) -> tuple[float, float | None]:
    """One session: (its CPU seconds, the viewer's own CPU seconds or None)."""
    port = free_port()
    args = [
        sys.executable, "-m", "blockcopy.cli", "run", "configs/ci.yaml", "--out", str(out), "--no-view",
        "--set", f"session.duration_s={seconds}", "--set", f"session.time_scale={time_scale}",
    ]  # fmt: skip
    if viewer:
        args += ["--set", f"roles.viewer.port={port}"]
    env = dict(os.environ, SDL_VIDEODRIVER="dummy")
    launcher = subprocess.Popen(args, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    client = None
    own: float | None = None
    pid = None
    node = shutil.which("node")
    while True:
        done, status, usage = os.wait4(launcher.pid, os.WNOHANG)
        if done:
            break
        if viewer and pid is None:
            found = sorted(out.rglob("session.json"))
            pid = viewer_pid(found[0]) if found else None
        if viewer and client is None and pid is not None and node is not None:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    client = subprocess.Popen(
                        [
                            node,
                            str(REPO / "tools/mcap-check/live-check.mjs"),
                            f"ws://127.0.0.1:{port}",
                            "3600",
                        ],
                        cwd=REPO,
                        stdout=subprocess.DEVNULL,
                        stderr=subprocess.DEVNULL,
                    )
        if pid is not None:
            own = proc_cpu_s(pid) or own
        time.sleep(0.2)
    launcher.returncode = os.waitstatus_to_exitcode(status)
    if client is not None:
        client.kill()
        client.wait()
    if launcher.returncode != 0:
        raise SystemExit(f"the session failed (exit {launcher.returncode}); see {out}")
    if viewer and client is None:
        raise SystemExit("no client connected to the viewer (is node installed? make test runs npm ci)")
    return usage.ru_utime + usage.ru_stime, own


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--pairs", type=int, default=3)
    parser.add_argument(
        "--seconds", type=float, default=150.0, help="session seconds per run (a trial plays)"
    )
    parser.add_argument("--time-scale", type=float, default=10.0)
    args = parser.parse_args()
    added, shares = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.pairs):
            base, _ = run(False, args.seconds, args.time_scale, Path(tmp) / f"off{i}")
            with_viewer, own = run(True, args.seconds, args.time_scale, Path(tmp) / f"on{i}")
            assert own is not None
            added.append(100 * (with_viewer - base) / base)
            shares.append(100 * own / base)
            print(
                f"pair {i + 1}: without {base:.1f} CPU s, with {with_viewer:.1f} CPU s"
                f" ({added[-1]:+.1f} %); the viewer itself {own:.2f} CPU s ({shares[-1]:.1f} %)",
                flush=True,
            )
    print(
        f"the viewer adds {statistics.median(added):+.1f} % CPU to the session (median of {args.pairs});"
        f" its own process {statistics.median(shares):.1f} % (target <= 5 %)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
