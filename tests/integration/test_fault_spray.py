"""Random bytes, wrong messages and well-typed messages with absurd values on every key of a running
session: it completes, its recording is intact and holds none of them, and every role counts what it
rejected."""

from __future__ import annotations

import random
import time
from pathlib import Path

import msgspec
import pytest

from runtime import keys
from runtime.bus import Bus, BusSettings
from runtime.messages import (
    MAX_AHEAD_NS,
    MAX_PAYLOAD_BYTES,
    MESSAGE_TYPES,
    GameEvent,
    GazeRay,
    RigidBodyPose,
    RoleStatus,
    encode,
)
from runtime.recording import read_messages, read_metadata
from tests.support.samples import SAMPLES
from tests.support.sessions import running_session

pytestmark = pytest.mark.slow


def garbage(rng: random.Random, key_type: str) -> bytes:
    """A payload that is not a valid message of ``key_type``."""
    choice = rng.randrange(6)
    if choice == 0:
        return rng.randbytes(rng.randrange(0, 200))
    if choice == 1:
        return b'{"t_ns": "soon"}'
    if choice == 2:
        return b"{" * rng.randrange(1, 50)
    if choice == 3:
        return b'{"t_ns": 1, "seq": 0, "' + b"x" * (MAX_PAYLOAD_BYTES + 10) + b'": 1}'
    wrong = [s for s in SAMPLES if type(s).__name__ != key_type]
    return encode(rng.choice(wrong))  # a valid message of another type


def absurd(rng: random.Random, key_type: str, now_ns: int) -> bytes:
    """A message of ``key_type`` with one value no subscriber may take: a seq MCAP cannot hold, a
    time before the session or days ahead of it, a coordinate of 1e308, no rotation, no direction."""
    cls = MESSAGE_TYPES[key_type]
    msg = next(s for s in SAMPLES if type(s) is cls and getattr(s, "valid", True))
    changes: list[dict[str, object]] = [
        {"seq": 2**32},
        {"seq": -1},
        {"t_ns": 2**64},
        {"t_ns": -5},
        {"t_ns": now_ns + 10**15},
    ]
    for name, value in msgspec.to_builtins(msg).items():
        if isinstance(value, float):
            changes.append({name: 1e308})
        elif isinstance(value, list) and value and isinstance(value[0], float):
            changes.append({name: (1e308, *value[1:])})
    if cls is RigidBodyPose:
        changes.append({"orientation_xyzw": (0.0, 0.0, 0.0, 0.0)})
    if cls is GazeRay:
        changes.append({"direction": (0.0, 0.0, 0.0)})
    return encode(msgspec.structs.replace(msg, **rng.choice(changes)))


def test_spray_every_key(tmp_path: Path) -> None:
    rng = random.Random(5)
    sent = 0
    statuses: dict[str, RoleStatus] = {}
    # the intruder stamps by the configured clock: the session keeps that one
    with running_session("configs/ci.yaml", tmp_path, "session.adaptive_time_scale=false") as session:
        session.wait_for_file()
        info = session.info
        settings = BusSettings(str(info["session_id"]), tuple(info["connect"]))  # type: ignore[arg-type]
        with Bus(settings, "intruder", session.clock) as bus:
            bus.subscribe_key(bus.keys.all_status, RoleStatus, lambda s: statuses.__setitem__(s.role, s))
            targets = [(bus.keys.data(*rs), t) for rs, t in keys.STREAM_TYPES.items()]
            targets += [(bus.keys.data("nobody", "nothing"), "none"), (bus.keys.control, "SessionControl")]
            pubs = {key: bus.session.declare_publisher(key) for key, _ in targets}
            end = time.monotonic() + 5
            while time.monotonic() < end and session.proc.poll() is None:
                key, key_type = rng.choice(targets)
                well_typed = key_type != "none" and rng.random() < 0.4
                pubs[key].put(
                    absurd(rng, key_type, bus.clock.now_ns()) if well_typed else garbage(rng, key_type)
                )
                sent += 1
                time.sleep(0.002)
            time.sleep(0.5)
            counted = {
                role: sum(v for k, v in s.counters.items() if "rejected" in k) for role, s in statuses.items()
            }
            absurd_counted = {
                role: {
                    kind: sum(v for k, v in s.counters.items() if k.startswith(kind))
                    for kind in ("rejected_out_of_range", "rejected_future")
                }
                for role, s in statuses.items()
            }
        status, stderr = session.finish(timeout_s=120)
    assert status == 0, stderr[-3000:]
    assert sent > 500
    for role in ("recorder", "game", "fusion", "participant"):
        assert counted.get(role, 0) > 0, (role, counted)
        assert all(absurd_counted[role].values()), (role, absurd_counted)
    (path,) = tmp_path.rglob("*.mcap")
    msgs = list(read_messages(path))  # every stored message is valid against its schema and bounds
    assert not any(r.key.endswith("nobody/nothing") for r in msgs)
    assert all(r.message.t_ns - r.log_time_ns <= MAX_AHEAD_NS for r in msgs)
    assert read_metadata(path)["blockcopy.summary"]["total_gaps"] == "0"
    events = [r.message for r in msgs if isinstance(r.message, GameEvent)]
    ends = [(e.kind, e.placed, e.complete_cells) for e in events if e.kind == "trial_complete"]
    assert any(e.kind == "trial_complete" and e.complete_cells == 24 for e in events), (ends, stderr[-3000:])
