"""Replay: device samples taken from a recording instead of a device, at their original timing.

:func:`replay_stream` is the ``replay`` backend of the optitrack, eyetracker and handle roles. The
role reads its stream (the channel ending in ``/<role>/<stream>``) from the recording at
``roles.<role>.replay.file`` and, at each ``start_trial``, republishes every sample at its original
time relative to the trial's start, stamped ``t_ns = start + (t_ns_recorded - start_recorded)``,
with ``replayed`` true and new ``seq`` numbers (``device_t_ns`` and every other field are kept as
recorded). Since ``t_ns`` is session time, a session at ``time_scale`` N replays N times faster by
itself. The session that replays a recording (``blockcopy replay``) is :mod:`blockcopy.replay`.

**The trial's start.** In the recording it is the game's ``trial_start`` event; without one, the
launcher's ``trial_start`` event; without that, the first sample of the stream. In the replaying
session it is the game's ``trial_start`` event for the started trial when both sessions have a
game (so replayed samples keep their exact offsets from the trial's start), otherwise the
``t_ns`` of the launcher's ``start_trial`` command. Samples recorded before the trial's start
(the recorder opens its file a little earlier) are published at once, with their earlier
``t_ns``; the game ignores handle events from before a trial's start, as it did when recording.

An ``end_trial`` ends the replay early, a new ``start_trial`` (another trial, or the same one
after the game was restarted) starts it again from the beginning, ``stop`` ends the role.
"""

from __future__ import annotations

import logging
import queue
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generic, TypeVar

import msgspec

from devices.backends import BackendError
from runtime import keys
from runtime.bus import Bus, Publisher
from runtime.config import (
    ReplaySection,
)
from runtime.messages import GameEvent, Message, SessionControl
from runtime.recording import (
    RecordingError,
    StartSource,
    TrialRecording,
    channel_topics,
)
from runtime.role import RoleContext
from runtime.streams import Stream

log = logging.getLogger(__name__)

M = TypeVar("M", bound=Message)

#: Longest real-time wait between looks at the stop signal and the launcher's commands.
POLL_S = 0.05
#: Real seconds to wait for the game's ``trial_start`` after ``start_trial`` before using the command.
GAME_START_WAIT_S = 2.0


class ReplayError(BackendError):
    """A recording that cannot be replayed (missing file, stream or metadata)."""


# --- reading a recording ---------------------------------------------------------------------------


def recorded_topics(path: Path | str) -> list[str]:
    """Every channel topic of a recording (:func:`runtime.recording.channel_topics`), as replay's
    errors: a file without a summary cannot be replayed."""
    try:
        topics = channel_topics(path)
    except OSError as err:
        raise ReplayError(f"{path}: cannot read ({err.strerror})") from err
    except RecordingError as err:
        raise ReplayError(str(err)) from err
    if topics is None:
        raise ReplayError(f"{path}: the recording has no summary (was it closed?)")
    return sorted(set(topics))


def topic_for(topics: Iterable[str], role_stream: Stream[Any]) -> str | None:
    """The topic ending in ``/<role>/<stream>``, or ``None``."""
    suffix = role_stream.suffix
    found = [t for t in topics if t.endswith(suffix)]
    if len(found) > 1:
        raise ReplayError(f"the recording has {len(found)} channels ending in {suffix}: {found}")
    return found[0] if found else None


@dataclass(frozen=True)
class RecordedTrack(Generic[M]):
    """One stream of a recorded trial: its samples in ``t_ns`` order and the trial's start."""

    samples: list[M]
    start_ns: int
    start_source: StartSource

    def offsets_ns(self) -> Iterator[tuple[int, M]]:
        """``(t_ns - start_ns, sample)`` for every sample, in order."""
        for sample in self.samples:
            yield sample.t_ns - self.start_ns, sample


def read_trial(
    path: Path | str, role_streams: Iterable[Stream[Any]]
) -> tuple[dict[Stream[Any], list[Message]], int, StartSource]:
    """The samples of each of ``role_streams`` that the recording has (in ``t_ns`` order), and
    the recorded trial's start (see the module's docstring) and where it came from."""
    streams = list(role_streams)
    try:
        trial = TrialRecording.open(path, (*streams, keys.GAME_EVENTS, keys.LAUNCHER_EVENTS))
    except RecordingError as err:
        raise ReplayError(str(err)) from err
    samples: dict[Stream[Any], list[Message]] = {s: trial.of(s) for s in streams if s in trial.topics}
    start_ns, source = trial.trial_start()
    return samples, start_ns, source


def load_track(path: Path | str, role_stream: Stream[M]) -> RecordedTrack[M]:
    """The samples of ``role_stream`` in the recording at ``path``, and the recording's trial start."""
    samples, start_ns, source = read_trial(path, [role_stream])
    if role_stream not in samples:
        raise ReplayError(
            f"{path}: no channel ending in /{'/'.join(role_stream)}; it has {recorded_topics(path)}"
        )
    typed: list[M] = []
    cls = role_stream.type
    for msg in samples[role_stream]:
        if not isinstance(msg, cls):
            raise ReplayError(
                f"{path}: {'/'.join(role_stream)} carries {type(msg).__name__}, not {cls.__name__}"
            )
        typed.append(msg)
    return RecordedTrack(typed, start_ns, source)


def as_replayed(sample: M, t_ns: int) -> M:
    """``sample`` at ``t_ns``, marked replayed when its type has the flag."""
    if "replayed" in type(sample).__struct_fields__:
        return msgspec.structs.replace(sample, t_ns=t_ns, replayed=True)
    return msgspec.structs.replace(sample, t_ns=t_ns)


# --- the replay backend ----------------------------------------------------------------------------


class TrialStarts:
    """Finds the current trial's start: the game's ``trial_start`` or the launcher's command."""

    def __init__(self, ctx: RoleContext, bus: Bus, use_game: bool):
        self._ctx = ctx
        self._use_game = use_game
        self._game: queue.SimpleQueue[GameEvent] = queue.SimpleQueue()
        if use_game:
            bus.subscribe(keys.GAME_EVENTS, self._on_event)

    def _on_event(self, event: GameEvent) -> None:
        if event.kind == "trial_start":
            self._game.put(event)

    def resolve(self, control: SessionControl) -> int | None:
        """The session time the trial of ``control`` started at; ``None`` if the role stopped."""
        if not self._use_game:
            return control.t_ns
        waited_s = 0.0
        while waited_s < GAME_START_WAIT_S:
            try:
                event = self._game.get(timeout=POLL_S)
            except queue.Empty:
                waited_s += POLL_S
                if self._ctx.stop.is_set():
                    return None
                continue
            if event.trial == control.trial and event.t_ns >= control.t_ns:
                return event.t_ns
        log.warning("no trial_start from the game within %.1f s: using the launcher's", GAME_START_WAIT_S)
        return control.t_ns


class Player(Generic[M]):
    """Publishes a recorded track against the session clock; one trial at a time."""

    def __init__(self, ctx: RoleContext, track: RecordedTrack[M], publisher: Publisher[M]):
        self.ctx, self.track, self.publisher = ctx, track, publisher
        self.published = 0

    def play(self, start_ns: int) -> SessionControl | None:
        """Publish the whole track for a trial that started at ``start_ns``. Returns the command
        that interrupted it (``end_trial``, ``start_trial``, ``stop``), or ``None`` when done."""
        clock = self.ctx.clock
        for offset_ns, sample in self.track.offsets_ns():
            due_ns = start_ns + offset_ns
            while True:
                control = next_control(self.ctx, 0.0)
                if control is not None and control.command in ("end_trial", "start_trial", "stop"):
                    return control
                if self.ctx.stop.is_set():
                    return None
                wait_s = (due_ns - clock.now_ns()) / clock.time_scale / 1e9
                if wait_s <= 0:
                    break
                self.ctx.stop.wait(min(wait_s, POLL_S))
            self.publisher.publish(as_replayed(sample, due_ns))
            self.published += 1
        return None


def next_control(ctx: RoleContext, timeout_s: float) -> SessionControl | None:
    taken = ctx.controls.take(timeout_s, limit=1)
    return taken[0] if taken else None


def replay_file(ctx: RoleContext, role: str) -> Path:
    section = getattr(ctx.config.roles, role, None)
    replay = getattr(section, "replay", None)
    if not isinstance(replay, ReplaySection) or replay.file is None:
        raise ReplayError(f"{role}: the replay backend needs roles.{role}.replay.file (a recording)")
    path = Path(replay.file)
    if not path.is_file():
        raise ReplayError(f"{role}: roles.{role}.replay.file {str(path)!r} is not a file")
    return path


def replay_stream(ctx: RoleContext, bus: Bus, stream: Stream[M]) -> int:
    """The ``replay`` backend: publish ``stream``'s recorded samples in every trial started."""
    role = stream.role
    path = replay_file(ctx, role)
    track = load_track(path, stream)
    publisher = bus.publisher(stream)
    starts = TrialStarts(ctx, bus, track.start_source == "game" and ctx.config.roles.game is not None)
    player = Player(ctx, track, publisher)
    log.info("%s: %d samples from %s (start: %s)", role, len(track.samples), path, track.start_source)
    ctx.stop.is_set()  # reading the file took a while: the main loop is live again from here
    bus.set_state("ready", f"replaying {len(track.samples)} samples of {path.name}")
    control: SessionControl | None = None
    while not ctx.stop.is_set():
        if control is None:
            control = next_control(ctx, POLL_S)
        if control is None or control.command != "start_trial":
            control = None
            continue
        start_ns = starts.resolve(control)
        if start_ns is None:
            break
        bus.set_state("running", f"trial {control.trial}: replaying from {start_ns} ns")
        control = player.play(start_ns)
        bus.count("replayed_trials")
        if control is None or control.command != "start_trial":
            bus.set_state("running", f"replayed {player.published} samples")
    return 0
