"""One role as a real process on a zenoh router in the test, the test playing launcher and peers."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from runtime.bus import Bus, BusSettings, zenoh_config
from runtime.clock import SessionClock
from runtime.config import load_config_text
from runtime.keys import SessionKeys
from runtime.launcher import free_port
from runtime.messages import RoleStatus, SessionControl
from runtime.role import SessionInfo

SESSION_ID = "roletest"


def wait_for(predicate: Callable[[], object], timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.01)


@dataclass
class RoleProcess:
    """The role's process and what the test's launcher bus has heard of it."""

    role: str
    info: SessionInfo
    proc: subprocess.Popen[bytes]
    log: Path
    clock: SessionClock
    keys: SessionKeys
    bus: Bus
    status: list[RoleStatus] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._control = self.bus.publisher_at(self.keys.control, SessionControl)
        self.bus.subscribe_key(self.keys.status(self.role), RoleStatus, self.status.append)

    def log_tail(self) -> str:
        return self.log.read_text(errors="replace")[-3000:]

    @property
    def counters(self) -> dict[str, int]:
        return dict(self.status[-1].counters) if self.status else {}

    def wait_detail(self, detail: str, timeout_s: float = 10) -> None:
        wait_for(
            lambda: self.status and self.status[-1].detail == detail, timeout_s, detail + self.log_tail()
        )

    def control(self, command: str, trial: int = 0) -> None:
        self._control.publish(
            SessionControl(t_ns=self.clock.now_ns(), command=command, trial=trial, trial_name="t")  # type: ignore[arg-type]
        )

    def put(self, role: str, stream: str, payload: bytes) -> None:
        """Publish raw bytes on the data key ``role/stream``, as any peer on the bus could."""
        self.bus.session.put(
            self.keys.data(role, stream), payload, congestion_control=zenoh.CongestionControl.BLOCK
        )

    def stop(self, timeout_s: float = 10) -> int:
        self.control("stop")
        return self.proc.wait(timeout=timeout_s)


@contextmanager
def role_process(
    role: str, config_text: str, tmp_path: Path, time_scale: float = 1.0
) -> Iterator[RoleProcess]:
    """A zenoh router, ``role`` as a process (``python -m runtime.role``) and the test's launcher bus
    (which serves the session clock); returns once the role is ready."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    info = SessionInfo(
        session_id=SESSION_ID,
        epoch_ns=time.time_ns(),
        time_scale=time_scale,
        connect=(endpoint,),
        session_dir=str(tmp_path / "session"),
        config_json=load_config_text(config_text, "test").to_json(),
    )
    info_path = tmp_path / "session.json"
    info_path.write_text(info.to_json())
    log = tmp_path / f"{role}.log"
    clock = SessionClock(info.epoch_ns, time_scale)
    env = dict(os.environ, SDL_VIDEODRIVER="dummy")
    with zenoh.open(zenoh_config("router", [endpoint], [])):
        launcher = Bus(BusSettings(SESSION_ID, info.connect), "launcher", clock, serve_clock=True)
        with launcher, log.open("wb") as out:
            proc = subprocess.Popen(
                [sys.executable, "-m", "runtime.role", role, str(info_path)], stdout=out, stderr=out, env=env
            )
            try:
                rp = RoleProcess(role, info, proc, log, clock, SessionKeys(SESSION_ID), launcher)
                wait_for(lambda: rp.status and rp.status[-1].state == "ready", 30, f"{role} ready")
                yield rp
            finally:
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
