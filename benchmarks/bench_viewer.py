"""What the live view costs a session: CPU with and without the ``viewer`` role.

Runs ``configs/ci.yaml`` for ``--seconds`` of session time (``session.duration_s``) at
``--time-scale``, alternately without and with the viewer, ``--pairs`` times. With the viewer, a
Foxglove WebSocket client (``tools/mcap-check/live-check.mjs``) watches the whole session,
subscribed as ``--client`` says:

- ``layout`` (the default): to the channels the layout's panels read
  (``docs/foxglove/blockcopy-layout.json``: the ``/scene/`` channels), as an experimenter's
  Foxglove with the layout open would be;
- ``every``: to every channel, the raw data keys at their full rates too (the worst case);
- ``none``: no client.

It prints per run:

- the session's CPU seconds: every process ``blockcopy run`` started (launcher, router, roles),
  from ``wait4`` of the launcher (the client's own CPU is the Foxglove app's, not counted);
- each role's own CPU seconds (``/proc/<pid>/stat``, sampled until it ends), the viewer's and
  the recorder's among them (with a viewer, the recorder publishes the scene it writes for it);

and the medians over the pairs of the viewer's cost: its own process plus what the recorder
spends more with it, in % of the session without the viewer. Target: <= 5 %. (The session's
total with − without is printed too, but at a time scale that keeps both cores busy, every role
gets less CPU when the viewer runs, so that difference says little.)

    .venv/bin/python benchmarks/bench_viewer.py [--pairs 3] [--seconds 150] [--time-scale 10]
        [--client layout|every|none]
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
#: live-check.mjs's arguments per ``--client`` (no --subscribe: every channel).
CLIENTS = {"layout": ["--subscribe", "/scene/"], "every": [], "none": None}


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


def role_cpu_s(out: Path) -> dict[str, float]:
    """The CPU seconds of each role process of the session writing to ``out``, now."""
    lines = subprocess.run(["pgrep", "-af", "runtime.role"], capture_output=True, text=True).stdout
    found = {}
    for line in lines.splitlines():
        pid, *cmd = line.split()
        if str(out) in line and len(cmd) > 3:
            cpu = proc_cpu_s(int(pid))
            if cpu is not None:
                found[cmd[3]] = cpu  # python -m runtime.role ROLE ...
    return found


def run(
    viewer: bool, seconds: float, time_scale: float, out: Path, client_args: list[str] | None
) -> tuple[float, dict[str, float]]:
    """One session: its CPU seconds, and each role's."""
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
    roles: dict[str, float] = {}
    node = shutil.which("node")
    while True:
        done, status, usage = os.wait4(launcher.pid, os.WNOHANG)
        if done:
            break
        roles.update(role_cpu_s(out))
        if viewer and client is None and client_args is not None and "viewer" in roles and node:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    check = str(REPO / "tools/mcap-check/live-check.mjs")
                    client = subprocess.Popen(
                        [node, check, f"ws://127.0.0.1:{port}", "3600", *client_args],
                        cwd=REPO,
                        stdout=subprocess.DEVNULL,
                        stderr=subprocess.DEVNULL,
                    )
        time.sleep(0.2)
    launcher.returncode = os.waitstatus_to_exitcode(status)
    if client is not None:
        client.kill()
        client.wait()
    if launcher.returncode != 0:
        raise SystemExit(f"the session failed (exit {launcher.returncode}); see {out}")
    if viewer and client is None and client_args is not None:
        raise SystemExit("no client connected to the viewer (is node installed? make test runs npm ci)")
    return usage.ru_utime + usage.ru_stime, roles


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--pairs", type=int, default=3)
    parser.add_argument(
        "--seconds", type=float, default=150.0, help="session seconds per run (a trial plays)"
    )
    parser.add_argument("--time-scale", type=float, default=10.0)
    parser.add_argument("--client", choices=sorted(CLIENTS), default="layout")
    args = parser.parse_args()
    added, costs = [], []
    client = CLIENTS[args.client]
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.pairs):
            base, without = run(False, args.seconds, args.time_scale, Path(tmp) / f"off{i}", client)
            total, with_ = run(True, args.seconds, args.time_scale, Path(tmp) / f"on{i}", client)
            own = with_["viewer"]
            recorder_more = with_["recorder"] - without["recorder"]
            added.append(100 * (total - base) / base)
            costs.append(100 * (own + recorder_more) / base)
            print(
                f"pair {i + 1}: session without the viewer {base:.1f} CPU s, with it {total:.1f}"
                f" ({added[-1]:+.1f} %); the viewer {own:.2f} CPU s, the recorder"
                f" {without['recorder']:.2f} -> {with_['recorder']:.2f}: the viewer's cost {costs[-1]:.1f} %",
                flush=True,
            )
    print(
        f"the viewer costs {statistics.median(costs):.1f} % of a session's CPU (its own process and the"
        f" recorder's extra; median of {args.pairs}; target <= 5 %); the session's total"
        f" {statistics.median(added):+.1f} %; client: {args.client}, time scale {args.time_scale:g}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
