"""The recorder role: every data key of the session into one MCAP file per trial.

The zenoh callback only queues ``(key, payload, receive time)``; a writer thread validates each
payload against its stream's message type and writes it. Payloads on unknown keys, that fail
validation, hold a value outside their bounds (``rejected_out_of_range``) or are stamped far ahead of
the receive time (``rejected_future``) are counted and logged, never written; a message the file
cannot hold is counted (``write_failed``) and skipped, and the file stays valid.
"""

from __future__ import annotations

import logging
import os
import struct
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import zenoh

from recorder.recover import RecoveryError, is_finished, recover, recover_in_place
from runtime.bus import Bus, Inbox
from runtime.clock import SessionClock
from runtime.keys import GAME_STATE, STREAM_TYPES
from runtime.messages import (
    MAX_PAYLOAD_BYTES,
    MESSAGE_TYPES,
    MessageError,
    OutOfRange,
    SessionControl,
    ahead_of_clock,
    decode,
)
from runtime.recording import ABANDONED_DIR, RecordingError, RecordingWriter, SessionMetadata, trial_file_name
from runtime.role import RoleContext
from runtime.scene import LIVE_LOG_TIME, SceneBuilder

log = logging.getLogger(__name__)

#: Samples queued between zenoh's callback and the writer: 10 s at 40,000/s, about 50 s of a
#: session at time scale 20 (7,500/s), minutes at 1x. A session's messages average about 750
#: bytes (a game state is 4 KB), so a full queue is about 300 MB (docs/performance.md).
#: A writer starved of CPU falls seconds behind; a small queue then blocked the callback, and the
#: push-back stalled every stream in the router behind it (the game got no tip for seconds).
INBOX_SIZE = 400_000
#: The longest the writer works through the queue before it looks at controls and stop again.
DRAIN_SLICE_S = 0.05
#: Samples taken from the queue at once (the slice's time is checked between batches).
DRAIN_BATCH = 128
#: At ``end_trial`` the recorder first takes in the game's stream up to the command's time (a
#: loaded machine delivers it late, and the trial's ``trial_complete`` is in it); it gives up only
#: when that stream has not moved on for this long (a recorder seconds behind on an overloaded
#: machine catches up however long it takes: 5 s in all lost a trial's end).
END_CATCH_UP_S = 5.0


def trial_file(session_dir: Path, index: int, name: str) -> Path:
    """``NN-name.mcap``; if that exists (a restarted recorder), the next ``NN-name.segK.mcap``:
    a restarted recorder never touches an earlier file."""
    path = session_dir / trial_file_name(index, name)
    k = 1
    while path.exists() or path.with_name(path.name + ".partial").exists():
        path = path.with_name(f"{path.stem.split('.seg')[0]}.seg{k}.mcap")
        k += 1
    return path


def recover_unfinished(session_dir: Path) -> list[Path]:
    """Recover every recording in ``session_dir`` that a crash left unfinished, including one whose
    recovery a crash cut short (its original kept as ``<name>.partial``, no ``<name>`` yet: a
    recorder restarted on a loaded machine was killed again while recovering), and remove the
    temporary files such a crash leaves."""
    recovered = []
    for tmp in sorted(session_dir.glob(".*.mcap.*.tmp")):
        pid = tmp.name.rsplit(".", 2)[-2].split("-")[0]
        if pid.isdigit() and not _alive(int(pid)):
            tmp.unlink(missing_ok=True)
    for partial in sorted(session_dir.glob("*.mcap.partial")):
        path = partial.with_name(partial.name.removesuffix(".partial"))
        if not path.exists():
            log.warning("%s: its recovery was cut short by a crash: recovering it again", path)
            try:
                recovered.append(recover(partial, path).output)
            except RecoveryError as err:
                log.error("cannot recover %s: %s", partial, err)
    for path in sorted(session_dir.glob("*.mcap")):
        if not is_finished(path):
            log.warning("%s was left unfinished by a crash: recovering it", path)
            try:
                recovered.append(recover_in_place(path).output)
            except RecoveryError as err:
                log.error("cannot recover %s: %s", path, err)
    return recovered


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


@dataclass
class RateMeter:
    """Messages per second of session time, per key, over the last second of real time."""

    clock: SessionClock  # its rate now: the pace may have changed it
    counts: dict[str, int] = field(default_factory=dict)
    since: float = field(default_factory=time.monotonic)
    rates: dict[str, float] = field(default_factory=dict)

    def add(self, key: str) -> None:
        self.counts[key] = self.counts.get(key, 0) + 1

    def update(self) -> dict[str, float]:
        now = time.monotonic()
        if now - self.since >= 1.0:
            dt_session = (now - self.since) * self.clock.time_scale
            self.rates = {k: round(n / dt_session, 1) for k, n in self.counts.items()}
            self.counts, self.since = {}, now
        return self.rates


class Recorder:
    """Owns the current trial's writer; fed from one thread."""

    def __init__(self, ctx: RoleContext):
        self.ctx = ctx
        self.writer: RecordingWriter | None = None
        self.trial: SessionControl | None = None
        self.files: list[Path] = []
        self.prefix = ctx.keys.prefix + "/"
        self.game_state_key = ctx.keys.data(*GAME_STATE)
        #: ``t_ns`` of the newest game state written (the game publishes one at >= 30 Hz).
        self.game_state_ns: int | None = None
        #: Where the scene messages written go live (the viewer's), if the session has a viewer.
        self.live: LiveScene | None = None

    def open(self, control: SessionControl) -> None:
        self.close()
        cfg = self.ctx.config
        path = trial_file(self.ctx.session_dir, control.trial, control.trial_name)
        meta = SessionMetadata(
            study=cfg.session.study,
            participant=cfg.session.participant,
            session=self.ctx.info.session_id,
            trial=control.trial,
            trial_name=control.trial_name,
            seed=control.seed,
            practice=control.practice,
            source="replay" if cfg.roles.replayed_from() else "live",
            replayed_from=cfg.roles.replayed_from() or "",
            time_scale=self.ctx.info.time_scale,
            epoch_ns=self.ctx.info.epoch_ns,
            config=cfg.to_json(),
            extra=cfg.recording_extra(control.trial),
        )
        self.writer = RecordingWriter(
            path, meta, config_yaml=cfg.to_yaml(), scene=SceneBuilder.for_config(cfg), on_scene=self.live
        )
        self.game_state_ns = None
        self.trial = control
        self.files.append(path)
        log.info("recording trial %d (%s) to %s", control.trial, control.trial_name, path)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            summary = self.writer.summary()
            gaps = sum(s["gaps"] for s in summary.values())
            log.info("closed %s: %d channels, %d gaps", self.writer.path, len(summary), gaps)
            self.writer = None

    def abandon(self) -> None:
        """Close the trial's file and move it to ``abandoned/`` (the trial is to be redone): kept,
        never overwritten, and out of the way of the study's readers and of the trial's new file."""
        writer = self.writer
        self.close()
        if writer is None:
            return
        folder = self.ctx.session_dir / ABANDONED_DIR
        folder.mkdir(exist_ok=True)
        k = 1
        while (target := folder / f"{writer.path.stem}.attempt{k}.mcap").exists():
            k += 1
        writer.path.rename(target)
        self.files = [target if f == writer.path else f for f in self.files]
        log.info("trial abandoned (to be redone): %s moved to %s", writer.path.name, target)

    def write(self, key: str, payload: bytes, recv_ns: int) -> tuple[str, str] | None:
        """Validate and write one sample; if it was not written, return the fault kind and why."""
        if not key.startswith(self.prefix):
            return "foreign_key", "not this session's"
        parts = key[len(self.prefix) :].split("/")
        type_name = STREAM_TYPES.get((parts[0], parts[1])) if len(parts) == 2 else None
        if type_name is None:
            return "unknown_key", "no stream of the protocol"
        if len(payload) > MAX_PAYLOAD_BYTES:
            return "oversized", f"{len(payload)} bytes"
        try:
            msg = decode(payload, MESSAGE_TYPES[type_name])
        except OutOfRange as err:
            return "out_of_range", str(err)
        except MessageError as err:
            return "malformed", str(err)
        ahead = ahead_of_clock(msg, recv_ns, self.ctx.clock.time_scale)
        if ahead is not None:
            return "future", ahead
        if self.writer is None:
            return "between_trials", ""
        try:
            self.writer.write_raw(key, type_name, payload, recv_ns, msg)
        except (RecordingError, struct.error, OverflowError) as err:  # the file stays valid
            return "write_failed", str(err)
        if key == self.game_state_key:
            self.game_state_ns = msg.t_ns
        return None

    def caught_up(self, end_ns: int) -> bool:
        """Whether the game's stream has been taken in up to ``end_ns`` (always, while no game
        state has come: no game runs). Its events travel the same path, so they are in too."""
        return self.game_state_ns is None or self.game_state_ns >= end_ns


class LiveScene:
    """The recorder's live copy of the scene channels it writes, for the live view
    (``roles.viewer``): each message on ``@scene/<name>`` as it is written, its log time in the
    attachment (:data:`runtime.scene.LIVE_LOG_TIME`). The view then shows the recording's own
    scene, made once. Best effort: a sample the transport cannot take at once is dropped
    (congestion control DROP), never the recorder slowed."""

    def __init__(self, bus: Bus) -> None:
        self.bus = bus
        self._pubs: dict[str, Any] = {}

    def __call__(self, topic: str, payload: bytes, log_ns: int) -> None:
        try:
            pub = self._pubs.get(topic)
            if pub is None:
                pub = self._pubs[topic] = self.bus.session.declare_publisher(
                    self.bus.keys.scene(topic), congestion_control=zenoh.CongestionControl.DROP
                )
            pub.put(payload, attachment=LIVE_LOG_TIME.pack(log_ns))
        except zenoh.ZError as err:  # the recording goes on without its live copy
            self.bus.fault("live_scene_failed", f"recorder: could not publish {topic} live: {err}")


def main(ctx: RoleContext) -> int:
    # Bounded: when the writer falls far behind (INBOX_SIZE), the zenoh callback blocks, which
    # pushes back through the transport to the publishers (congestion control BLOCK) instead of
    # growing without limit and losing the backlog if the recorder is stopped.
    inbox: Inbox[tuple[str, bytes, int]] = Inbox(bound=INBOX_SIZE, when_full="block")
    recorder = Recorder(ctx)
    meter = RateMeter(ctx.clock)
    ctx.session_dir.mkdir(parents=True, exist_ok=True)
    recover_unfinished(ctx.session_dir)
    with ctx.open_bus() as bus:
        clock = ctx.clock

        def on_sample(key: str, payloads: list[bytes]) -> None:
            now_ns = clock.now_ns()
            inbox.put_many([(key, p, now_ns) for p in payloads])

        bus.subscribe_raw_many(ctx.keys.all_data, on_sample)
        if ctx.config.roles.viewer is not None:
            recorder.live = LiveScene(bus)
        bus.set_state("ready", "idle")
        while True:
            for control in ctx.controls.take():
                drain(inbox, recorder, meter, bus)
                if control.command == "prepare_trial":
                    recorder.open(control)
                    bus.set_state("running", f"recording {control.trial}")
                elif control.command == "end_trial":
                    catch_up(inbox, recorder, meter, bus, control.t_ns, ctx.stop)
                    recorder.close()
                    bus.set_state("running", f"closed {control.trial}")
                elif control.command == "abandon_trial":
                    catch_up(inbox, recorder, meter, bus, control.t_ns, ctx.stop)  # the redo's event is in
                    recorder.abandon()
                    bus.set_state("running", f"abandoned {control.trial}")
            if ctx.stop.is_set():
                drain(inbox, recorder, meter, bus)
                break
            drain(inbox, recorder, meter, bus, timeout_s=0.05)
        recorder.close()
        bus.set_state("done", f"{len(recorder.files)} files")
    return 0


def catch_up(
    inbox: Inbox[tuple[str, bytes, int]],
    recorder: Recorder,
    meter: RateMeter,
    bus: Bus,
    end_ns: int,
    stop: threading.Event,
) -> None:
    """Write what arrives until the game's stream is in up to ``end_ns``; give up once it has
    not moved on for ``END_CATCH_UP_S``, or when the role is stopped (the main loop then writes
    what is queued). Checking ``stop`` is also the main loop's liveness mark: a catch-up of
    seconds is work, not a hang."""
    deadline = time.monotonic() + END_CATCH_UP_S
    reached = recorder.game_state_ns
    while not recorder.caught_up(end_ns) and not stop.is_set():
        if recorder.game_state_ns != reached:  # still coming in: slow, not stopped
            reached, deadline = recorder.game_state_ns, time.monotonic() + END_CATCH_UP_S
        if time.monotonic() > deadline:
            bus.fault("end_not_caught_up", f"recorder: the game had not reached {end_ns} at end_trial")
            return
        drain(inbox, recorder, meter, bus, timeout_s=0.02)


def drain(
    inbox: Inbox[tuple[str, bytes, int]],
    recorder: Recorder,
    meter: RateMeter,
    bus: Bus,
    timeout_s: float = 0.0,
) -> None:
    """Write everything queued; with ``timeout_s``, first wait that long for something to arrive."""
    deadline = time.monotonic() + DRAIN_SLICE_S
    batch = inbox.take(timeout_s, limit=DRAIN_BATCH)
    if batch:  # how long what is written now waited in the queue (the pace reads it)
        bus.note_behind(bus.clock.now_ns() - batch[0][2])
    while batch:
        for key, payload, recv_ns in batch:
            fault = recorder.write(key, payload, recv_ns)
            if fault is None:
                meter.add(key)
            else:
                kind, why = fault
                if kind == "between_trials":
                    bus.count(kind)
                elif kind == "write_failed":
                    bus.fault(kind, f"recorder: could not write a sample on {key}: {why}")
                else:
                    bus.fault(f"rejected_{kind}", f"recorder: rejected a {kind} sample on {key}: {why}")
        if time.monotonic() > deadline:  # back to the main loop: controls, stop, liveness
            break
        batch = inbox.take(limit=DRAIN_BATCH)
    bus.rates_hz = meter.update()
    if recorder.writer is not None:
        recorder.writer.maybe_flush()
