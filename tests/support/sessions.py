"""Running real sessions from tests: `blockcopy` as a subprocess, as a user runs it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import zenoh

from runtime.bus import BusSettings
from runtime.clock import SessionClock
from runtime.keys import SessionKeys
from runtime.messages import RoleStatus, decode

REPO = Path(__file__).resolve().parents[2]


def cli(*args: str) -> list[str]:
    """The command line of ``blockcopy ARGS``, run by this interpreter."""
    return [sys.executable, "-m", "blockcopy.cli", *args]


def run_args(config: str | Path, out: Path, *settings: str) -> list[str]:
    """``run CONFIG --out OUT --no-view`` with ``--set`` overrides."""
    return ["run", str(config), "--out", str(out), "--no-view", *overrides(*settings)]


def blockcopy(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """Run ``blockcopy ARGS`` to the end (offscreen)."""
    env = dict(os.environ, SDL_VIDEODRIVER="dummy")
    return subprocess.run(
        cli(*args),
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def overrides(*settings: str) -> list[str]:
    """``--set`` flags for ``key=value`` strings."""
    return [flag for s in settings for flag in ("--set", s)]


def run_session(
    config: str | Path, out: Path, *settings: str, timeout: float = 300
) -> subprocess.CompletedProcess[str]:
    """Run ``blockcopy run CONFIG --out OUT --no-view`` with ``--set`` overrides to the end."""
    return blockcopy(*run_args(config, out, *settings), timeout=timeout)


@dataclass
class RunningSession:
    """A ``blockcopy run`` in progress."""

    proc: subprocess.Popen[str]
    out: Path

    def wait_for_file(self, pattern: str = "*.mcap", timeout_s: float = 40) -> Path:
        deadline = time.monotonic() + timeout_s
        while not (found := sorted(self.out.rglob(pattern))):
            assert self.proc.poll() is None, self.proc.stderr.read() if self.proc.stderr else "exited"
            assert time.monotonic() < deadline, f"no {pattern} after {timeout_s} s"
            time.sleep(0.05)
        return found[0]

    @property
    def session_json(self) -> Path:
        return self.wait_for_file("session.json")

    @property
    def info(self) -> dict[str, object]:
        return dict(json.loads(self.session_json.read_text()))

    @property
    def clock(self) -> SessionClock:
        info = self.info
        return SessionClock(int(info["epoch_ns"]), float(info["time_scale"]))  # type: ignore[arg-type]

    def role_pid(self, role: str) -> int | None:
        """The pid of the session's ``role`` process (None while there is not exactly one)."""
        out = subprocess.run(
            ["pgrep", "-f", f"runtime.role {role} {self.session_json}"], capture_output=True, text=True
        ).stdout.split()
        return int(out[0]) if len(out) == 1 else None

    def wait_pid(self, role: str, timeout_s: float = 60) -> int:
        """The pid of ``role`` once there is exactly one (a restarted role may not be up yet); fails
        with the launcher's output if the session ends first. Never 0: ``os.kill(0, ...)`` would
        signal the test's own process group."""
        deadline = time.monotonic() + timeout_s
        while (pid := self.role_pid(role)) is None:
            assert self.proc.poll() is None, self.proc.stderr.read()[-3000:] if self.proc.stderr else "ended"
            assert time.monotonic() < deadline, f"no single {role} process after {timeout_s} s"
            time.sleep(0.05)
        return pid

    def finish(self, timeout_s: float = 180) -> tuple[int, str]:
        """Wait for the end; (exit status, stderr)."""
        _, stderr = self.proc.communicate(timeout=timeout_s)
        return self.proc.returncode, stderr


@contextmanager
def running_session(config: str, out: Path, *settings: str) -> Iterator[RunningSession]:
    """Start ``blockcopy run CONFIG --out OUT`` with ``--set`` overrides; killed if left running."""
    env = dict(os.environ, SDL_VIDEODRIVER="dummy")
    proc = subprocess.Popen(
        cli(*run_args(config, out, *settings)),
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        yield RunningSession(proc, out)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for pipe in (proc.stdout, proc.stderr):  # left open, a failed test warns in the next one
            if pipe is not None:
                pipe.close()


@contextmanager
def watching_status(session: RunningSession, role: str) -> Iterator[list[RoleStatus]]:
    """Collect ``role``'s heartbeats (its ``@status``, with its counters) while the block runs: a
    passive zenoh subscriber, which publishes nothing (a ``Bus`` would publish its own clock
    measurements and heartbeats into the session it watches)."""
    info = session.info
    settings = BusSettings(str(info["session_id"]), tuple(info["connect"]))  # type: ignore[arg-type]
    statuses: list[RoleStatus] = []

    def on_sample(sample: zenoh.Sample) -> None:
        statuses.append(decode(sample.payload.to_bytes(), RoleStatus))

    with zenoh.open(settings.zenoh_config()) as z:
        subscriber = z.declare_subscriber(SessionKeys(settings.session_id).status(role), on_sample)
        try:
            yield statuses
        finally:
            subscriber.undeclare()


def control(session: RunningSession, *args: str) -> subprocess.CompletedProcess[str]:
    """``blockcopy control SESSION ARGS`` on a running session (the experimenter's controls)."""
    return blockcopy("control", str(session.session_json), *args, timeout=60)


def wait_for_trial(session: RunningSession, timeout_s: float = 120) -> None:
    """Until the launcher says trial 0 runs (asked with ``blockcopy control ... status``)."""
    deadline = time.monotonic() + timeout_s
    while True:
        assert session.proc.poll() is None, "the session ended"
        reply = control(session, "status")
        if reply.returncode == 0 and "trial 0 runs" in reply.stdout:
            return
        assert time.monotonic() < deadline, f"trial 0 did not start in {timeout_s} s"
        time.sleep(0.5)
