"""What every role process shares: its context, its entry point, and the registry of roles.

The launcher starts each role as ``python -m runtime.role ROLE SESSION_JSON --parent PID``; a role
ends when that launcher is gone (:func:`watch_parent`). The session file
(written by the launcher) holds the resolved config, the session id, the clock's epoch and scale and
the bus endpoints. Roles are looked up by name in :data:`ROLE_MODULES`; nothing in a config names
code to import.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType

from runtime.bus import Bus, BusSettings, Inbox
from runtime.clock import SessionClock
from runtime.config import SessionConfig, load_config_json
from runtime.keys import SessionKeys
from runtime.messages import SessionControl
from runtime.security import client_security
from runtime.streams import ROLES, ROUTER

log = logging.getLogger(__name__)
#: How often a role started by the launcher checks that the launcher is still there.
ORPHAN_POLL_S = 0.25
#: After the launcher died, how long a role may take to finish (the recorder its file) before it exits.
ORPHAN_EXIT_S = 8.0

#: role name → module with ``main(ctx: RoleContext) -> int`` (declared in runtime/streams.py).
ROLE_MODULES = {r.name: r.module for r in (ROUTER, *ROLES)}


@dataclass(frozen=True)
class SessionInfo:
    """The launcher's hand-over to every role."""

    session_id: str
    epoch_ns: int
    time_scale: float
    connect: tuple[str, ...]
    session_dir: str
    config_json: str
    multicast_scouting: bool = False

    def to_json(self) -> str:
        d = self.__dict__.copy()
        d["connect"] = list(self.connect)
        return json.dumps(d)

    @classmethod
    def from_json(cls, text: str) -> SessionInfo:
        d = json.loads(text)
        d["connect"] = tuple(d["connect"])
        return cls(**d)


class StopSignal(threading.Event):
    """The role's stop flag, which is also its liveness mark.

    Every role loop checks ``ctx.stop`` at least every 200 ms of real time; each check records the
    time, and the heartbeat reports how long ago the last one was, so a main loop that hangs (while
    zenoh's threads and the heartbeat thread still run) shows up as hung.
    """

    def __init__(self) -> None:
        super().__init__()
        self.last_check = time.monotonic()

    def is_set(self) -> bool:
        self.last_check = time.monotonic()
        return super().is_set()

    def wait(self, timeout: float | None = None) -> bool:
        self.last_check = time.monotonic()
        result = super().wait(timeout)
        self.last_check = time.monotonic()
        return result

    def loop_age_s(self) -> float:
        return time.monotonic() - self.last_check


@dataclass
class RoleContext:
    """A role's view of its session: config, clock, bus settings, and the stop signal."""

    role: str
    info: SessionInfo
    config: SessionConfig
    clock: SessionClock
    stop: StopSignal = field(default_factory=StopSignal)
    #: the launcher's commands, in order (the bus's control subscription puts them)
    controls: Inbox[SessionControl] = field(default_factory=Inbox)

    @property
    def keys(self) -> SessionKeys:
        return SessionKeys(self.info.session_id)

    @property
    def session_dir(self) -> Path:
        return Path(self.info.session_dir)

    def bus_settings(self) -> BusSettings:
        security = client_security(self.config.bus.security, self.role)
        return BusSettings(self.info.session_id, self.info.connect, self.info.multicast_scouting, security)

    @contextmanager
    def open_bus(self, listen_control: bool = True) -> Iterator[Bus]:
        """This role's bus; with ``listen_control`` the launcher's commands feed ``controls``
        and ``stop``."""
        self.stop.is_set()  # the work before the bus (loading a model, say) is not a hang
        with Bus(self.bus_settings(), self.role, self.clock, self.stop.loop_age_s) as bus:
            if listen_control:
                bus.subscribe_key(self.keys.control, SessionControl, self._on_control)
            yield bus

    def _on_control(self, msg: SessionControl) -> None:
        if msg.command == "time_scale":  # the clock's, not the role's: applied here, at once
            if msg.time_scale is not None and msg.epoch_ns is not None:
                self.clock.set_rate(msg.epoch_ns, msg.time_scale)
            return
        self.controls.put(msg)
        if msg.command == "stop":
            self.stop.set()

    def wait_stop(self, timeout_s: float) -> bool:
        return self.stop.wait(timeout_s)


#: The session clock's rate now, when the pace has changed it (runtime/pace.py): ``[epoch_ns,
#: time_scale]`` in the session directory, so that a role started since starts on it (session.json
#: keeps the configured scale and the first epoch, as the recordings' metadata do).
PACE_FILE = "pace.json"


def make_context(role: str, info: SessionInfo) -> RoleContext:
    config = load_config_json(info.config_json)
    clock = SessionClock(info.epoch_ns, info.time_scale)
    with contextlib.suppress(OSError, ValueError, TypeError):
        epoch_ns, time_scale = json.loads((Path(info.session_dir) / PACE_FILE).read_text())
        clock.set_rate(int(epoch_ns), float(time_scale))
    return RoleContext(role, info, config, clock)


def write_pace(session_dir: Path, epoch_ns: int, time_scale: float) -> None:
    """Record the clock's rate now for roles started later (:data:`PACE_FILE`), atomically."""
    tmp = session_dir / f".{PACE_FILE}.tmp"
    tmp.write_text(json.dumps([epoch_ns, time_scale]))
    os.replace(tmp, session_dir / PACE_FILE)


def watch_parent(parent_pid: int, stop: threading.Event, exit_after_s: float = ORPHAN_EXIT_S) -> None:
    """End this process when ``parent_pid`` (the launcher) is gone: ``stop`` first, so the role
    finishes as on a ``stop`` command (the recorder closes its file), then, if it is still running
    ``exit_after_s`` later, a hard exit. Polls ``os.getppid()``: an orphan is re-parented."""

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(ORPHAN_POLL_S)
        log.warning("the launcher (pid %d) is gone: stopping", parent_pid)
        stop.set()
        time.sleep(exit_after_s)
        log.error("still running %.0f s after the launcher died: exiting", exit_after_s)
        logging.shutdown()
        os._exit(3)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def run(
    role: str,
    info_path: Path,
    main: Callable[[RoleContext], int] | None = None,
    parent_pid: int | None = None,
) -> int:
    logging.basicConfig(
        level=logging.INFO,
        format=f"%(asctime)s {role} %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    ctx = make_context(role, SessionInfo.from_json(info_path.read_text()))

    def on_signal(signum: int, frame: FrameType | None) -> None:
        ctx.stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    if parent_pid is not None:
        watch_parent(parent_pid, ctx.stop)
    if main is None:
        main = importlib.import_module(ROLE_MODULES[role]).main
    return int(main(ctx))


def entry() -> None:
    parser = argparse.ArgumentParser(description="run one role of a study session")
    parser.add_argument("role", choices=sorted(ROLE_MODULES))
    parser.add_argument("session_json", type=Path)
    parser.add_argument("--parent", type=int, help="end when this process (the launcher) is gone")
    args = parser.parse_args()
    sys.exit(run(args.role, args.session_json, parent_pid=args.parent))


if __name__ == "__main__":
    entry()
