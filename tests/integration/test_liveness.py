"""Liveness on a loaded machine: sessions finish beside CPU-bound neighbours, the supervisor never
kills a starved role but still catches a stopped one, and no role outlives a killed launcher."""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest

from runtime.bus import Bus, BusSettings
from runtime.clock import SessionClock
from runtime.messages import GameEvent, RoleStatus, SessionEvent
from runtime.recording import read_messages, read_metadata
from tests.support.load import busy_loops, session_pids, throttled
from tests.support.sessions import run_session, running_session

pytestmark = pytest.mark.slow

#: (time scale, trials, first seed): 30 trials over the three scales, every trial its own seed.
PLAN = [(5, 8, 300), (10, 10, 400), (20, 12, 500)]


def trials(n: int, seed: int) -> str:
    return "[" + ", ".join(f"{{name: live{i}, seed: {seed + i}}}" for i in range(n)) + "]"


def check_trial(path: Path) -> None:
    summary = json.loads(read_metadata(path)["blockcopy.summary"]["channels"])
    for key, s in summary.items():
        assert s["gaps"] == 0 and s["out_of_order"] == 0, (path.name, key, s)
    events = [r.message for r in read_messages(path) if isinstance(r.message, GameEvent)]
    places = [e for e in events if e.kind == "place"]
    assert len(places) == 19, (path.name, len(places))
    assert any(e.kind == "trial_complete" and e.complete_cells == 24 for e in events), path.name


@pytest.mark.timeout(2400)
@pytest.mark.parametrize(("scale", "n", "seed"), PLAN)
def test_every_trial_completes_beside_two_busy_loops(tmp_path: Path, scale: int, n: int, seed: int) -> None:
    with busy_loops(2):
        result = run_session(
            "configs/ci.yaml",
            tmp_path,
            f"session.time_scale={scale}",
            f"session.trials={trials(n, seed)}",
            f"roles.participant.seed={seed}",
            timeout=2000,  # a backstop only: a trial that stops placing fails after its trial timeout
        )
    assert result.returncode == 0, result.stderr[-3000:]
    files = sorted(tmp_path.rglob("*.mcap"))
    assert len(files) == n
    for path in files:
        check_trial(path)


def watch_heartbeats(info: dict[str, object], role: str, gaps: list[float], stop: threading.Event) -> None:
    """Record the gaps between ``role``'s heartbeats as this process receives them, and at ``stop``
    the silence since the last one (a role starved to the end sends none that would close it)."""
    settings = BusSettings(str(info["session_id"]), tuple(info["connect"]))  # type: ignore[arg-type]
    clock = SessionClock(int(info["epoch_ns"]), float(info["time_scale"]))  # type: ignore[arg-type]
    last: list[float] = []

    def on_status(msg: RoleStatus) -> None:
        now = time.monotonic()
        if last:
            gaps.append(now - last[0])
        last[:] = [now]

    with Bus(settings, "observer", clock) as bus:
        bus.subscribe_key(bus.keys.status(role), RoleStatus, on_status)
        stop.wait()
        if last:
            gaps.append(time.monotonic() - last[0])


def test_a_starved_role_lives_and_a_stopped_one_is_caught(tmp_path: Path) -> None:
    settings = (
        "session.time_scale=5",
        "session.adaptive_time_scale=false",  # times below are read at the configured scale
        "roles.fusion.restart=on-failure",
        "roles.fusion.backoff_s=0.1",
        f"session.trials={trials(1, 700)}",
    )
    gaps: list[float] = []
    stop = threading.Event()
    with running_session("configs/ci.yaml", tmp_path, *settings) as session:
        session.wait_for_file("00-live0.mcap")
        eyetracker = session.wait_pid("eyetracker")
        assert eyetracker is not None
        watcher = threading.Thread(target=watch_heartbeats, args=(session.info, "eyetracker", gaps, stop))
        watcher.start()
        time.sleep(1)
        with throttled(eyetracker):  # 5 ms of CPU a second
            time.sleep(8)
        stop.set()
        watcher.join()
        time.sleep(1)
        assert session.role_pid("eyetracker") == eyetracker, "the starved eye tracker was replaced"
        clock, scale = session.clock, float(session.info["time_scale"])  # type: ignore[arg-type]
        stopped_at = clock.now_ns()
        os.kill(session.wait_pid("fusion"), signal.SIGSTOP)
        status, stderr = session.finish()
    assert status == 0, stderr[-3000:]
    # the starvation was real: the heartbeat went silent for longer than the hang timeout (1 s)
    assert max(gaps) > 1.0, f"the eye tracker's heartbeat was never late (longest gap {max(gaps):.2f} s)"
    events = [r.message for p in sorted(tmp_path.rglob("*.mcap")) for r in read_messages(p)]
    hung = [e for e in events if isinstance(e, SessionEvent) and e.kind == "role_hung"]
    assert [e.role for e in hung] == ["fusion"], hung
    caught_s = (hung[0].t_ns - stopped_at) / scale / 1e9
    print(f"longest heartbeat gap while starved {max(gaps):.2f} s; stopped fusion caught in {caught_s:.2f} s")
    assert caught_s < 2.0, f"the stopped fusion was caught after {caught_s:.2f} s"


def test_killing_the_launcher_ends_every_role_and_keeps_the_recording(tmp_path: Path) -> None:
    with running_session("configs/ci.yaml", tmp_path) as session:
        path = session.wait_for_file()
        time.sleep(2)
        pids = session_pids(session.session_json)
        assert len(pids) == 8, pids  # router, recorder and the six others of ci.yaml
        session.proc.send_signal(signal.SIGKILL)
        session.proc.communicate()
        deadline = time.monotonic() + 10
        while (left := [p for p in pids if Path(f"/proc/{p}").exists() and not zombie(p)]) and (
            time.monotonic() < deadline
        ):
            time.sleep(0.1)
        assert not left, f"roles still running 10 s after the launcher died: {left}"
    # the recorder closed its file on the way out: the summary is there and every message reads
    assert "blockcopy.summary" in read_metadata(path)
    assert sum(1 for _ in read_messages(path)) > 1000


def zombie(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True
    return stat[stat.rindex(")") + 2] == "Z"
