"""The game role as a real process on a real zenoh router, driven by this test as launcher and devices."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from runtime.bus import Bus, BusSettings
from runtime.clock import SessionClock
from runtime.config import load_config_text
from runtime.keys import FUSION_TIP, GAME_EVENTS, GAME_STATE, HANDLE_EVENTS, SessionKeys
from runtime.messages import GameEvent, GameState, HandleEvent, RoleStatus, SessionControl, TipPosition
from runtime.role import SessionInfo
from tests.support.roles import free_port, wait_for

TIME_SCALE = 2.0
STATE_RATE_HZ = 60.0
SESSION_ID = "gametest"


@dataclass
class Session:
    info: SessionInfo
    router: subprocess.Popen[bytes]
    game: subprocess.Popen[bytes]
    game_log: Path
    shots: Path

    def log_tail(self) -> str:
        return self.game_log.read_text(errors="replace")[-3000:]


@dataclass
class Received:
    """What the fake launcher hears, filled on zenoh's thread."""

    states: list[tuple[float, GameState]] = field(default_factory=list)
    events: list[GameEvent] = field(default_factory=list)
    status: RoleStatus | None = None
    lock: threading.Lock = field(default_factory=threading.Lock)

    def on_state(self, msg: GameState) -> None:
        with self.lock:
            self.states.append((time.monotonic(), msg))

    def on_event(self, msg: GameEvent) -> None:
        with self.lock:
            self.events.append(msg)

    def on_status(self, msg: RoleStatus) -> None:
        self.status = msg

    def last_state(self) -> GameState | None:
        with self.lock:
            return self.states[-1][1] if self.states else None


def start(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    env = dict(os.environ, SDL_VIDEODRIVER="dummy")
    with log.open("wb") as out:
        return subprocess.Popen(
            [sys.executable, "-m", "runtime.role", *args], stdout=out, stderr=subprocess.STDOUT, env=env
        )


def stop_process(p: subprocess.Popen[bytes]) -> None:
    if p.poll() is None:
        p.terminate()
        try:
            p.wait(timeout=3)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


@pytest.fixture(params=["offscreen", "window"])
def session(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Session]:
    """A router and the game role (``window`` uses SDL's dummy driver, so nothing is visible)."""
    port = free_port()
    shots = tmp_path / "shots" / "game.png"
    text = f"game:\n  display: {request.param}\n  state_rate_hz: {STATE_RATE_HZ}\n  screenshot: '{shots}'\n"
    info = SessionInfo(
        session_id=SESSION_ID,
        epoch_ns=time.time_ns(),
        time_scale=TIME_SCALE,
        connect=(f"tcp/127.0.0.1:{port}",),
        session_dir=str(tmp_path),
        config_json=load_config_text(text, "test").to_json(),
    )
    info_path = tmp_path / "session.json"
    info_path.write_text(info.to_json())
    router = start(["router", str(info_path)], tmp_path / "router.log")
    wait_for(lambda: _listening(port), 10, "the router to listen")
    game_log = tmp_path / "game.log"
    game = start(["game", str(info_path)], game_log)
    try:
        yield Session(info, router, game, game_log, shots)
    finally:
        stop_process(game)
        stop_process(router)


def _listening(port: int) -> bool:
    try:
        socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
        return True
    except OSError:
        return False


def test_game_role_picks_publishes_state_at_rate_and_stops(session: Session) -> None:
    info = session.info
    clock = SessionClock(info.epoch_ns, info.time_scale)
    keys = SessionKeys(info.session_id)
    got = Received()
    with Bus(BusSettings(info.session_id, info.connect), "launcher", clock) as bus:
        bus.subscribe_key(keys.status("game"), RoleStatus, got.on_status)
        bus.subscribe(GAME_STATE, got.on_state)
        bus.subscribe(GAME_EVENTS, got.on_event)
        control = bus.publisher_at(keys.control, SessionControl)
        tips = bus.publisher(FUSION_TIP)
        handle = bus.publisher(HANDLE_EVENTS)

        wait_for(lambda: got.status is not None and got.status.state == "ready", 20, session.log_tail())
        wait_for(lambda: control.matching and tips.matching and handle.matching, 5, "the game's subscribers")
        control.publish(SessionControl(t_ns=clock.now_ns(), command="start_trial", trial=1, seed=7))

        def trial_state() -> GameState | None:
            s = got.last_state()
            return s if s is not None and s.trial == 1 and s.running else None

        wait_for(trial_state, 5, "a running state of trial 1")
        measure_from = len(got.states)
        state = trial_state()
        assert state is not None
        stock0 = next(o for o in state.objects if o.id == "stock/0")
        assert stock0.present and stock0.block_type == 0

        x_mm, y_mm = stock0.x_mm, stock0.y_mm
        at_stock0 = TipPosition(t_ns=clock.now_ns(), x_mm=x_mm, y_mm=y_mm, z_mm=20.0, valid=True)
        tips.publish(at_stock0)
        wait_for(lambda: (s := got.last_state()) is not None and s.tip_x_mm == stock0.x_mm, 5, "the tip")
        pull = handle.publish(HandleEvent(t_ns=clock.now_ns(), device_t_ns=0, kind="trigger_down"))

        def picks() -> list[GameEvent]:
            return [e for e in list(got.events) if e.kind == "pick"]

        wait_for(picks, 5, "a pick event")
        pick = picks()[0]
        assert (pick.trial, pick.object_id, pick.block_type, pick.handle_seq) == (1, "stock/0", 0, pull.seq)
        assert got.events[0].kind == "trial_start"

        def holding() -> bool:
            s = got.last_state()
            return s is not None and s.held is not None and s.held.block_type == 0 and s.gripper == "closed"

        wait_for(holding, 5, "the gripper to close on the piece")
        time.sleep(max(0.0, 1.2 - (time.monotonic() - got.states[measure_from][0])))
        with got.lock:
            window = got.states[measure_from:]
        check_rate(window)

        control.publish(SessionControl(t_ns=clock.now_ns(), command="end_trial", trial=1))
        trial_shot = session.shots.with_name("game-trial01.png")
        wait_for(trial_shot.exists, 5, f"{trial_shot}")
        wait_for(lambda: got.status is not None and got.status.detail == "ended trial 1", 5, "the detail")
        # The heartbeat can carry the detail before the next state tick: the state follows within a tick.
        wait_for(lambda: not got.states[-1][1].running, 5, "a state of the ended trial")
        with got.lock:
            after = got.states[-1][1]
        assert not after.running and after.trial == 1

        control.publish(SessionControl(t_ns=clock.now_ns(), command="stop"))
        stopped_at = time.monotonic()
        code = session.game.wait(timeout=3)
        assert code == 0, session.log_tail()
        assert time.monotonic() - stopped_at < 3
        assert session.shots.exists()
        assert [e.kind for e in got.events] == ["trial_start", "pick"]


def check_rate(window: list[tuple[float, GameState]]) -> None:
    """States have consecutive ``seq``, ticks ``1 / rate`` apart in session time, and arrive at that
    rate (scaled to session time) in real time too."""
    assert len(window) > 50
    seqs = [s.seq for _, s in window]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    (first_s, first), (last_s, last) = window[0], window[-1]
    n = len(window) - 1
    session_rate_hz = n / ((last.t_ns - first.t_ns) / 1e9)
    received_rate_hz = n / ((last_s - first_s) * TIME_SCALE)
    assert session_rate_hz == pytest.approx(STATE_RATE_HZ, rel=0.1)
    assert received_rate_hz == pytest.approx(STATE_RATE_HZ, rel=0.1)
