"""The launcher: starts every role as its own process, runs the trials, and ends the session.

Order: router, recorder (the others wait until it listens), the other roles; then each trial is
``prepare_trial`` (the recorder opens its file and acknowledges), ``start_trial`` (the game starts),
the game's ``trial_complete`` (or ``duration_s`` for sessions without a game), ``end_trial``
(the recorder closes the file). Ctrl-C or SIGTERM ends the session early: ``stop`` to every role,
then SIGTERM, then SIGKILL, all within 5 s. A role that dies is reported with its exit code and the
last lines of its log, and the session ends with a nonzero status.
"""

from __future__ import annotations

import datetime
import logging
import os
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import IO

import zenoh

from runtime import keys
from runtime.bus import Bus, BusSettings, Publisher
from runtime.clock import SessionClock
from runtime.config import SessionConfig
from runtime.experimenter import ExperimenterDesk, RedoTrial, SessionAborted
from runtime.keys import SessionKeys
from runtime.messages import (
    GameEvent,
    GameState,
    RoleStatus,
    SessionControl,
    SessionEvent,
    SessionEventKind,
)
from runtime.pace import Pace
from runtime.role import SessionInfo, write_pace
from runtime.security import client_security
from runtime.status import StatusBoard, StatusView
from runtime.streams import ROLES
from runtime.supervision import HangJudge, probe

log = logging.getLogger(__name__)

STOP_GRACE_S = 3.0
POLL_S = 0.02
#: Between a trial's last event and the command that closes its file: the event reaches the recorder.
END_SETTLE_S = 0.25
#: How long the recorder may stand still (no CPU used) before closing a trial's file counts as
#: failed; however long it works through its queue does not count.
RECORDER_CLOSE_S = 10.0
KILL_GRACE_S = 1.5
#: Real seconds a replayed trial may wait, without any role taking in a sample, for its roles to take
#: in every replayed sample (fusion and the game can be far behind on a loaded machine).
REPLAY_DRAIN_S = 30.0


class SessionFailed(Exception):
    """The session could not complete; the message says why."""


class SessionTimedOut(SessionFailed):
    """What the session waited for did not come (:meth:`Launcher.wait_until`)."""


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def resolve_listen(endpoint: str) -> str:
    """``tcp/127.0.0.1:0`` → the same endpoint with a free port."""
    if endpoint.endswith(":0"):
        return f"{endpoint[:-2]}:{free_port()}"
    return endpoint


@dataclass
class RoleProcess:
    name: str
    popen: subprocess.Popen[bytes]
    log_path: Path
    log_file: IO[bytes]

    def tail(self, lines: int = 12) -> str:
        self.log_file.flush()
        try:
            text = self.log_path.read_text(errors="replace").splitlines()
        except OSError:
            return ""
        return "\n".join(text[-lines:])


@dataclass
class SessionResult:
    session_dir: Path
    recordings: list[Path]
    completed_trials: int
    exit_code: int
    failures: list[str] = field(default_factory=list)


class Launcher:
    """Runs one session from a resolved config."""

    def __init__(self, config: SessionConfig, out_dir: Path | None = None, view: bool | None = None):
        self.config = config
        s = config.session
        stamp = datetime.datetime.now().strftime("%Y%m%dT%H%M%S")
        self.session_id = s.session_id or f"{s.participant}-{stamp}-{os.getpid()}"
        base = Path(out_dir) if out_dir is not None else Path(s.output_dir)
        self.session_dir = (base / s.participant / self.session_id).resolve()
        self.endpoint = resolve_listen(config.bus.listen)
        self.info = SessionInfo(
            session_id=self.session_id,
            epoch_ns=time.time_ns(),
            time_scale=s.time_scale,
            connect=(self.endpoint, *config.bus.connect),
            session_dir=str(self.session_dir),
            config_json=config.to_json(),
            multicast_scouting=config.bus.multicast_scouting,
        )
        self.clock = SessionClock(self.info.epoch_ns, s.time_scale)
        self.procs: dict[str, RoleProcess] = {}
        self.board = StatusBoard(roles=config.roles.enabled(), trials=len(s.trials))
        self.events: queue.SimpleQueue[GameEvent] = queue.SimpleQueue()
        self.interrupted = threading.Event()
        self.failures: list[str] = []
        self.view_enabled = sys.stdout.isatty() if view is None else view
        self.control: Publisher[SessionControl] | None = None
        self.session_events: Publisher[SessionEvent] | None = None
        self.restarts: dict[str, int] = {}
        self.trial_command: Callable[[str], SessionControl] | None = None
        self.judge = HangJudge(s.hang_timeout_s)
        # the pace of a simulated session at a high time scale (runtime/pace.py)
        simulated = config.roles.participant is not None and config.roles.game is not None
        self.pace = Pace(s.time_scale, s.adaptive_time_scale and simulated and s.duration_s is None)
        self._pace_sent = 0.0
        self.desk = ExperimenterDesk(self._send_trial_command, self._record_request, time.monotonic)

    # --- processes ---
    def spawn(self, role: str) -> None:
        info_path = self.session_dir / "session.json"
        log_path = self.session_dir / "logs" / f"{role}.log"
        log_file = log_path.open("ab")
        env = dict(os.environ)
        if self.config.roles.game is not None and self.config.game.display == "offscreen":
            env["SDL_VIDEODRIVER"] = "dummy"
        popen = subprocess.Popen(
            [sys.executable, "-m", "runtime.role", role, str(info_path), "--parent", str(os.getpid())],
            stdout=log_file,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=env,
            start_new_session=True,  # Ctrl-C reaches the launcher only; it stops the roles in order
        )
        self.procs[role] = RoleProcess(role, popen, log_path, log_file)

    def check_processes(self) -> None:
        """Detect roles that died (exit) or hang, and apply their restart policy. A late heartbeat
        alone is load, not a hang: :class:`runtime.supervision.HangJudge` decides on evidence."""
        now = time.monotonic()
        for role, seen in list(self.board.seen_at.items()):
            if role not in self.procs and role in self.board.roles:
                verdict = self.judge.remote(self.board.status.get(role), now - seen, now)
                if verdict is not None:
                    msg = f"remote role {role} hangs: {verdict}"
                    self.publish_event("role_hung", role, None, msg)
                    self.failures.append(msg)
                    raise SessionFailed(msg)
        for role, p in list(self.procs.items()):
            code = p.popen.poll()
            if code is not None:
                self.on_failure(role, code, "role_died")
                continue
            status = self.board.status.get(role)
            if role == "router" or status is None or status.state not in ("ready", "running"):
                continue
            verdict = self.judge.local(role, status, now - self.board.seen_at[role], p.popen.pid, now)
            if verdict is not None:
                log.warning("role %s hangs (%s): killing it", role, verdict)
                p.popen.kill()
                p.popen.wait()
                self.judge.forget(role)
                self.on_failure(role, p.popen.returncode, "role_hung", verdict)

    def on_failure(self, role: str, code: int, kind: str, detail: str = "") -> None:
        p = self.procs[role]
        self.board.exited[role] = code
        self.board.status.pop(role, None)
        self.publish_event(kind, role, code, detail)
        policy = self.config.roles.supervision(role) if role != "router" else None
        done = self.restarts.get(role, 0)
        if code == 0 and role == "game":
            raise SessionFailed("the game window was closed")
        if policy is None or policy.restart == "never" or done >= policy.max_restarts:
            what = "hung" if kind == "role_hung" else f"exited with code {code}"
            msg = f"role {role} {what}; last lines of {p.log_path}:\n{p.tail()}"
            self.failures.append(msg)
            raise SessionFailed(msg)
        time.sleep(policy.backoff_s * 2**done)
        self.restarts[role] = done + 1
        self.board.restarts[role] = done + 1
        self.board.exited.pop(role, None)
        p.log_file.close()
        self.spawn(role)
        self.wait_until(
            lambda: self.board.state_of(role) in ("ready", "running"),
            self.config.session.startup_timeout_s,
            f"{role} to restart",
            since=self.startup_progress([role]),
        )
        if self.trial_command is not None:
            if role == "recorder":  # a new segment file for the running trial
                index = self.trial_command("prepare_trial").trial
                self.send(self.trial_command("prepare_trial"))
                self.wait_until(
                    lambda: self.board.detail_of("recorder") == f"recording {index}", 10.0, "the new segment"
                )
            elif role == "game":  # the game's state is gone: the trial starts again
                self.send(self.trial_command("start_trial"))
        self.publish_event("role_restarted", role, code, f"restart {done + 1} of {policy.max_restarts}")
        log.warning("role %s restarted (%d of %d)", role, done + 1, policy.max_restarts)

    def publish_event(
        self, kind: str, role: str | None = None, code: int | None = None, detail: str = ""
    ) -> None:
        if self.session_events is not None:
            self.session_events.publish(
                SessionEvent(
                    t_ns=self.clock.now_ns(),
                    kind=kind,  # type: ignore[arg-type]
                    role=role,
                    exit_code=code,
                    restarts=self.restarts.get(role, 0) if role else 0,
                    detail=detail,
                )
            )

    def send(self, msg: SessionControl) -> None:
        assert self.control is not None
        self.control.publish(msg)

    def _send_trial_command(self, kind: str) -> None:
        if self.trial_command is not None:
            self.send(self.trial_command(kind))

    def _record_request(self, kind: SessionEventKind, detail: str) -> None:
        self.publish_event(kind, "experimenter", detail=detail)

    def stop_all(self, control: Publisher[SessionControl] | None) -> None:
        if control is not None:
            try:
                control.publish(SessionControl(t_ns=self.clock.now_ns(), command="stop"))
            except Exception as err:  # the bus may be half-closed on a failure path
                log.warning("could not send stop: %s", err)
        order = [r for r in self.procs if r != "router"] + (["router"] if "router" in self.procs else [])
        deadline = time.monotonic() + STOP_GRACE_S
        for role in order:
            p = self.procs[role].popen
            if role == "router":
                p.send_signal(signal.SIGTERM)
            while p.poll() is None and time.monotonic() < deadline:
                time.sleep(0.02)
        for role in order:
            p = self.procs[role].popen
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + KILL_GRACE_S
        for role in order:
            p = self.procs[role].popen
            try:
                p.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                log.warning("role %s did not stop: killed", role)
                p.kill()
                p.wait()
        for rp in self.procs.values():
            rp.log_file.close()

    # --- bus callbacks (zenoh's thread: short) ---
    def on_status(self, msg: RoleStatus) -> None:
        now = time.monotonic()
        self.board.update_status(msg, now)
        self.pace.note(msg.role, msg.behind_ms, now)

    def keep_pace(self) -> None:
        """Change the time scale when the pace says so (runtime/pace.py), and tell every role the
        one in force again each second while it is not the configured one (a role started since)."""
        if self.control is None:
            return
        now = time.monotonic()
        change = self.pace.step(now)
        nominal = self.pace.scale == self.config.session.time_scale
        if change is None and (nominal or now - self._pace_sent < 1.0):
            return
        if change is not None:
            old, new, why = change
            epoch_ns = self.clock.rescale(new)
            write_pace(self.session_dir, epoch_ns, new)
            self.publish_event("time_scale", detail=f"{old:g} -> {new:g}: {why} (epoch_ns {epoch_ns})")
            log.info("time scale %g -> %g: %s", old, new, why)
        self._pace_sent = now
        self.send(
            SessionControl(
                t_ns=self.clock.now_ns(),
                command="time_scale",
                time_scale=self.clock.time_scale,
                epoch_ns=self.clock.epoch_ns,
            )
        )

    def on_state(self, msg: GameState) -> None:
        self.board.update_game(msg)

    # --- the session ---
    def wait_until(
        self, predicate: object, timeout_s: float, what: str, since: Callable[[], float] | None = None
    ) -> None:
        """Poll ``predicate`` until it holds; fail after ``timeout_s``, counted from the call or, with
        ``since``, from the (monotonic) time it returns: a bound on standing still, not on taking long."""
        assert callable(predicate)
        start = time.monotonic()
        while not predicate():
            self.check_processes()
            try:
                self.keep_pace()
            except Exception:  # the pace only makes a loaded session easier: it never ends one
                log.exception("the pace failed: the time scale stays %g from now on", self.clock.time_scale)
                self.pace.enabled = False
            self.desk.serve()
            if self.interrupted.is_set():
                raise KeyboardInterrupt
            if (
                time.monotonic()
                > self.desk.progress_since(since() if since is not None else start) + timeout_s
            ):
                idle = " without progress" if since is not None else ""
                raise SessionTimedOut(f"timed out after {timeout_s:.0f} s{idle} waiting for {what}")
            asleep = time.monotonic()
            time.sleep(POLL_S)
            woke = time.monotonic()
            self.judge.note_lag(woke - asleep - POLL_S, woke)  # how starved this machine is

    def run(self) -> SessionResult:
        self.session_dir.mkdir(parents=True, exist_ok=True)
        (self.session_dir / "logs").mkdir(exist_ok=True)
        (self.session_dir / "session.json").write_text(self.info.to_json())
        (self.session_dir / "config.yaml").write_text(self.config.to_yaml())
        previous = {sig: signal.signal(sig, self._on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            self.spawn("router")
            security = client_security(self.config.bus.security, "launcher")
            settings = BusSettings(self.session_id, self.info.connect, self.info.multicast_scouting, security)
            with self.connect(settings) as bus, StatusView(self.board, self.view_enabled):
                self.control = bus.publisher_at(bus.keys.control, SessionControl)
                self.session_events = bus.publisher(keys.LAUNCHER_EVENTS)
                bus.subscribe_key(bus.keys.all_status, RoleStatus, self.on_status)
                bus.subscribe(keys.GAME_STATE, self.on_state)
                bus.subscribe(keys.GAME_EVENTS, self.events.put)
                bus.serve(bus.keys.request, self.desk.on_query)
                for stream in (keys.INTENT_PICK, keys.INTENT_PLACE):
                    bus.subscribe(stream, self.board.update_prediction)
                try:
                    self.start_roles()
                    bus.set_state("running")
                    self.run_trials()
                except SessionAborted as err:
                    self.failures.append(f"aborted by the experimenter ({err})")
                    self.end_aborted_trial()
                except KeyboardInterrupt:
                    self.failures.append("interrupted by a signal")
                    log.warning("interrupted: stopping every role")
                except SessionFailed as err:
                    if str(err) not in self.failures:
                        self.failures.append(str(err))
                finally:
                    self.stop_all(self.control)
        except SessionFailed as err:  # the launcher's own bus never came up
            self.failures.append(str(err))
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            if any(p.popen.poll() is None for p in self.procs.values()):
                self.stop_all(None)
        recordings = sorted(self.session_dir.glob("*.mcap"))
        completed = self.board.completed
        ok = completed == len(self.config.session.trials) and not self.failures
        return SessionResult(self.session_dir, recordings, completed, 0 if ok else 1, self.failures)

    @contextmanager
    def connect(self, settings: BusSettings) -> Iterator[Bus]:
        """The launcher's bus, once the router it just started listens. A client session (a
        secured bus) fails at once while nothing listens, so it is retried until
        ``startup_timeout_s``; the error names the endpoint, or the router's exit and log."""
        timeout_s = self.config.session.startup_timeout_s
        deadline = time.monotonic() + timeout_s
        router = self.procs["router"]
        while True:
            bus = Bus(settings, "launcher", self.clock, serve_clock=True)
            try:
                bus.__enter__()
                break
            except zenoh.ZError as err:
                if router.popen.poll() is not None:
                    raise SessionFailed(
                        f"the router exited with code {router.popen.returncode} before it listened on"
                        f" {self.endpoint}; last lines of {router.log_path}:\n{router.tail()}"
                    ) from err
                if time.monotonic() > deadline or self.interrupted.is_set():
                    raise SessionFailed(
                        f"could not connect to the router on {self.endpoint} within {timeout_s:.0f} s: {err}"
                    ) from err
                time.sleep(0.1)
        try:
            yield bus
        finally:
            bus.close()

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        self.interrupted.set()

    def start_roles(self) -> None:
        timeout = self.config.session.startup_timeout_s
        roles = self.config.roles.enabled()
        remote = [r for r in roles if self.config.roles.supervision(r).launch == "remote"]
        for role in remote:
            info = self.session_dir / "session.json"
            print(
                f"waiting for {role}: on its PC run  blockcopy join {role} {info}",
                file=sys.stderr,
                flush=True,
            )
        if "recorder" in roles:
            if "recorder" not in remote:
                self.spawn("recorder")
            self.wait_until(
                lambda: self.board.state_of("recorder") == "ready",
                timeout,
                "the recorder",
                since=self.startup_progress(["recorder"]),
            )
        for role in roles:
            if role != "recorder" and role not in remote:
                self.spawn(role)
        self.wait_until(
            lambda: all(self.board.state_of(r) in ("ready", "running") for r in roles),
            timeout,
            "every role to be ready (" + ", ".join(roles) + ")",
            since=self.startup_progress(roles),
        )
        if "viewer" in roles:
            url = self.board.detail_of("viewer")
            print(
                f"live view: {url} (in Foxglove: Open connection, Foxglove WebSocket)",
                file=sys.stderr,
                flush=True,
            )

    def working(self, role: str) -> Callable[[], float]:
        """When ``role``'s local process last used CPU, for :meth:`wait_until`'s ``since``: the
        recorder working through seconds of backlog at a trial's end on an overloaded machine is
        slow, not stuck (its own catch-up gives up when the game's stream stops coming). A
        remote role, or one without ``/proc``, gives the time of the call: a plain bound."""
        last = time.monotonic()
        before: int | None = None

        def since() -> float:
            nonlocal last, before
            proc = self.procs.get(role)
            sample = probe(proc.popen.pid) if proc is not None else None
            if sample is not None:
                if before is not None and sample.cpu_ns > before:
                    last = time.monotonic()
                before = sample.cpu_ns
            return last

        return since

    def startup_progress(self, roles: Sequence[str]) -> Callable[[], float]:
        """When the start-up of ``roles`` last moved, for :meth:`wait_until`'s ``since``: a role
        reported for the first time or became ready, or a local role that has not yet reported
        (Python still importing, on a loaded machine for many seconds) used CPU. So
        ``session.startup_timeout_s`` bounds a start-up standing still, and a role that reports
        but never gets ready (a tracker that does not answer) has that long from its first report;
        a slow machine only makes start-up slower."""
        last = time.monotonic()
        reported: set[str] = set()
        ready: set[str] = set()
        cpu_ns: dict[str, int] = {}

        def since() -> float:
            nonlocal last
            now = time.monotonic()
            for role in roles:
                if role in self.board.status:  # it reports (since its last start)
                    if role not in reported:
                        reported.add(role)
                        last = now
                    if self.board.state_of(role) in ("ready", "running") and role not in ready:
                        ready.add(role)
                        last = now
                    continue
                proc = self.procs.get(role)
                sample = probe(proc.popen.pid) if proc is not None else None
                if sample is not None:
                    if sample.cpu_ns > cpu_ns.get(role, sample.cpu_ns):
                        last = now
                    cpu_ns[role] = sample.cpu_ns
            return last

        return since

    def run_trials(self) -> None:
        trials = self.config.session.trials
        index = 0
        while index < len(trials):
            trial = trials[index]
            try:
                self.run_trial(index, trial.name, trial.seed, trial.practice)
            except RedoTrial:
                self.abandon_trial(index)
                continue
            finally:
                self.desk.end_trial()
            self.board.completed += 1
            index += 1

    def abandon_trial(self, index: int) -> None:
        """End a trial that is to be redone: the game stops it, the recorder closes its file and
        moves it to ``abandoned/``; the trial then runs again from its start."""
        command = self.trial_command
        assert command is not None
        self.desk.end_trial()
        self.publish_event("trial_end", detail=f"{self.config.session.trials[index].name} (to be redone)")
        time.sleep(END_SETTLE_S)  # the events reach the recorder before the file closes
        self.send(command("abandon_trial"))
        self.trial_command = None
        if "recorder" in self.config.roles.enabled():
            self.wait_until(
                lambda: self.board.detail_of("recorder") == f"abandoned {index}",
                10.0,
                "the recorder to close",
            )

    def end_aborted_trial(self) -> None:
        """The experimenter aborted the session: close the running trial's file with what it has
        (and the abort's event in it) before every role stops."""
        command, self.trial_command = self.trial_command, None
        if command is None:
            return
        self.publish_event("trial_end", detail="aborted")
        time.sleep(END_SETTLE_S)
        self.send(command("end_trial"))
        if "recorder" in self.config.roles.enabled():
            index = command("end_trial").trial
            try:
                self.wait_until(
                    lambda: self.board.detail_of("recorder") == f"closed {index}",
                    10.0,
                    "the recorder to close",
                )
            except SessionFailed as err:  # stop_all still lets it finish the file
                log.warning("after the abort: %s", err)

    def run_trial(self, index: int, name: str, seed: int, practice: bool) -> None:
        control = self.control
        assert control is not None
        cfg = self.config
        self.board.trial = (index, name)

        def command(kind: str) -> SessionControl:
            return SessionControl(
                t_ns=self.clock.now_ns(),
                command=kind,  # type: ignore[arg-type]
                trial=index,
                trial_name=name,
                seed=seed,
                practice=practice,
            )

        self.trial_command = command

        if "recorder" in cfg.roles.enabled():
            control.publish(command("prepare_trial"))
            self.wait_until(
                lambda: self.board.detail_of("recorder") == f"recording {index}", 10.0, "the recorder's file"
            )
        not_before_ns = round(cfg.session.first_trial_after_s * 1e9)
        if index == 0 and self.clock.now_ns() < not_before_ns:
            self.wait_until(
                lambda: self.clock.now_ns() >= not_before_ns,
                cfg.session.first_trial_after_s / cfg.session.time_scale + 30,
                "the first trial's start time",
            )
        self.publish_event("trial_start", detail=name)
        start = command("start_trial")
        start_ns = start.t_ns
        control.publish(start)
        self.desk.start_trial(index)
        if cfg.roles.game is not None and cfg.session.duration_s is None:
            # A loaded machine makes a trial take longer, in session time too (the roles get less CPU
            # per session second); only a trial that stops placing is abandoned.
            limit_s = cfg.session.trial_timeout_s / cfg.session.time_scale
            self.board.progress_at["placements"] = time.monotonic()
            try:
                self.wait_until(
                    lambda: self._trial_complete(index),
                    limit_s,
                    f"trial {name} to complete",
                    since=lambda: self.board.progress_at["placements"],
                )
            except SessionTimedOut as err:  # not a role that died or hung: that says why itself
                raise SessionTimedOut(
                    f"{err} ({self._stall_report(limit_s)}){self._players_report()}"
                ) from None
        else:
            duration_s = cfg.session.duration_s or 10.0
            end_ns = start_ns + int(duration_s * 1e9)
            scale = cfg.session.time_scale

            def over() -> bool:  # the duration, not counting the pauses
                paused_ns = int(self.desk.paused_s() * scale * 1e9)
                return not self.desk.paused and self.clock.now_ns() >= end_ns + paused_ns

            self.wait_until(over, duration_s / scale + 30, "")
            if cfg.roles.replayed_from() is not None:
                drained, progress = self.replay_drained()
                self.wait_until(
                    drained, REPLAY_DRAIN_S, "the replayed samples to be taken in", since=progress
                )
        self.desk.end_trial()
        time.sleep(END_SETTLE_S)  # let the last samples of the trial reach the recorder
        self.trial_command = None
        self.publish_event("trial_end", detail=name)
        time.sleep(0.05)
        control.publish(command("end_trial"))
        if "recorder" in cfg.roles.enabled():
            self.wait_until(
                lambda: self.board.detail_of("recorder") == f"closed {index}",
                RECORDER_CLOSE_S,
                "the recorder to close",
                since=self.working("recorder"),
            )

    def replay_drained(self) -> tuple[Callable[[], bool], Callable[[], float]]:
        """For a replay session's trial: whether every replay role has published its whole track
        and every role has taken in every sample of the replayed streams and of what fusion made of
        them (its ``received:`` and ``rejected*:`` counts on those keys equal the publisher's
        ``sent:``), so that the trial ends only once fusion and the game have seen the last samples,
        however far behind a loaded machine puts them; and when those counts last moved."""
        replaying = [
            role
            for role in ("optitrack", "eyetracker", "handle")
            if (section := getattr(self.config.roles, role)) is not None and section.backend == "replay"
        ]
        keys_of = SessionKeys(self.session_id)
        watched = {
            keys_of.data(*stream)
            for spec in ROLES
            if spec.name in (*replaying, "fusion")
            for stream in spec.publishes
        }
        last = [time.monotonic(), -1.0]

        def drained() -> bool:
            sent: dict[str, int] = {}
            taken: dict[tuple[str, str], int] = {}
            for st in list(self.board.status.values()):
                for name, n in st.counters.items():
                    kind, _, key = name.partition(":")
                    if key not in watched:
                        continue
                    if kind == "sent":
                        sent[key] = sent.get(key, 0) + n
                    elif kind == "received" or kind.startswith("rejected"):
                        taken[(st.role, key)] = taken.get((st.role, key), 0) + n
            total = float(sum(taken.values()))
            if total != last[1]:
                last[:] = [time.monotonic(), total]
            finished = all((self.board.detail_of(r) or "").startswith("replayed") for r in replaying)
            return (
                finished
                and all(n >= sent.get(key, 0) for (_, key), n in taken.items())
                and fusion_done(self.board.status.get("fusion"))
            )

        def fusion_done(status: RoleStatus | None) -> bool:
            """Fusion has published a tip per pose and a gaze point per ray it received (its sent
            counts would otherwise still grow after the status that the others are compared with)."""
            if status is None:
                return True
            c = status.counters
            return all(
                c.get(f"sent:{keys_of.data(*out)}", 0) >= c.get(f"received:{keys_of.data(*source)}", 0)
                for out, source in (
                    (keys.FUSION_TIP, keys.OPTITRACK_POSE),
                    (keys.FUSION_GAZE, keys.EYETRACKER_GAZE),
                )
            )

        return drained, lambda: last[0]

    def _stall_report(self, limit_s: float) -> str:
        """Who stopped making progress: the roles (and the placements) idle for half the limit."""
        b = self.board
        idle = [(who, age) for who, age in b.stalled(time.monotonic(), limit_s / 2) if who != "launcher"]
        what = ", ".join(f"{who} for {age:.0f} s" for who, age in idle) or "every role kept sending"
        return f"placed {b.placed}/{b.to_place}; no progress from {what}"

    def _players_report(self) -> str:
        """What the game and the participant last said of themselves: their detail and counters
        (a participant's replans and delays say why nothing is placed), and the participant log's
        last lines."""
        lines = []
        for role in ("game", "participant"):
            status = self.board.status.get(role)
            if status is None:
                continue
            counts = {
                k: v
                for k, v in sorted(status.counters.items())
                if v and not k.startswith(("sent:", "received:"))
            }
            lines.append(f"{role} ({status.state}, {status.detail or 'no detail'}): {counts}")
        proc = self.procs.get("participant")
        if proc is not None and (tail := proc.tail(6)):
            lines.append(f"last lines of {proc.log_path}:\n{tail}")
        return "".join(f"\n  {line}" for line in lines)

    def _trial_complete(self, index: int) -> bool:
        try:
            while True:
                ev = self.events.get_nowait()
                self.board.last_event = ev
                if ev.kind == "trial_complete" and ev.trial == index:
                    return True
        except queue.Empty:
            return False
