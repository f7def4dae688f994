"""The handle role: trigger pulls and releases and rotate presses, as they happen.

Backends: ``simulated`` (the simulated participant's fingers), ``serial`` (the robot's handle),
``keyboard`` (manual play), ``replay``.
"""

from __future__ import annotations

import heapq
import threading

from devices.backends import Backend, pick
from runtime import keys
from runtime.bus import Bus
from runtime.messages import HandleCommand, HandleEvent
from runtime.role import RoleContext


def run_simulated(ctx: RoleContext, bus: Bus) -> int:
    """Each command becomes an event at its planned time (the participant plans slightly ahead)."""
    from devices.simulated import HANDLE_DEVICE_OFFSET_NS

    pending: list[tuple[int, int, HandleCommand]] = []
    lock = threading.Lock()
    arrived = threading.Event()

    def on_command(cmd: HandleCommand) -> None:
        with lock:
            heapq.heappush(pending, (cmd.at_ns, cmd.seq, cmd))
        arrived.set()

    bus.subscribe(keys.PARTICIPANT_HANDLE, on_command)
    pub = bus.publisher(keys.HANDLE_EVENTS)
    bus.set_state("ready")
    while not ctx.stop.is_set():
        with lock:
            due = pending[0] if pending else None
        if due is None:
            arrived.wait(0.05)
            arrived.clear()
            continue
        now = ctx.clock.now_ns()
        if due[0] > now:
            wait_s = min(0.05, (due[0] - now) / 1e9 / ctx.clock.time_scale)
            arrived.wait(wait_s)
            arrived.clear()
            continue
        with lock:
            heapq.heappop(pending)
        t = max(due[0], 0)
        if now - due[0] > 20_000_000:
            bus.count("late_commands")
        pub.publish(HandleEvent(t_ns=t, device_t_ns=t + HANDLE_DEVICE_OFFSET_NS, kind=due[2].kind))
    return 0


def run_serial(ctx: RoleContext, bus: Bus) -> int:
    from devices.serial_handle import run_serial as run

    return run(ctx, bus)


def run_keyboard(ctx: RoleContext, bus: Bus) -> int:
    from devices.manual import run_keyboard_handle

    return run_keyboard_handle(ctx, bus)


def run_replay(ctx: RoleContext, bus: Bus) -> int:
    from devices.replay import replay_stream

    return replay_stream(ctx, bus, keys.HANDLE_EVENTS)


BACKENDS: dict[str, Backend] = {
    "simulated": run_simulated,
    "serial": run_serial,
    "keyboard": run_keyboard,
    "replay": run_replay,
}


def main(ctx: RoleContext) -> int:
    cfg = ctx.config.roles.handle
    assert cfg is not None
    backend = pick("handle", BACKENDS, cfg.backend)
    with ctx.open_bus() as bus:
        return backend(ctx, bus)
