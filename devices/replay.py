"""Replay: device samples taken from a recording instead of a device, at their original timing.

Two parts:

- :func:`replay_stream` is the ``replay`` backend of the optitrack, eyetracker and handle roles.
  The role reads its stream (the channel ending in ``/<role>/<stream>``) from the recording at
  ``roles.<role>.replay.file`` and, at each ``start_trial``, republishes every sample at its
  original time relative to the trial's start, stamped ``t_ns = start + (t_ns_recorded -
  start_recorded)``, with ``replayed`` true and new ``seq`` numbers (``device_t_ns`` and every other
  field are kept as recorded). Since ``t_ns`` is session time, a session at ``time_scale`` N replays
  N times faster by itself.
- :func:`replay_main` is ``blockcopy replay FILE.mcap [--speed N]``: a session whose device roles
  are replay backends of FILE, built from the config the recording carries (its metadata, else its
  ``config.yaml`` attachment) with the recorded trial (name, seed) as the only trial, no simulated
  participant, ``time_scale`` N, and ``duration_s`` the recording's length plus 1 s of real time:
  every recorded sample is replayed and the roles downstream (fusion, game, predictor, recorder)
  finish with the last ones before the trial ends. The game plays the trial again from the same
  seed and the same tip and handle events, so it makes the same picks and places, provided that
  the game and fusion combine their input streams by ``t_ns`` rather than by arrival order
  (``docs/devices-manual-replay.md``).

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

import json
import logging
import queue
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Generic, Literal, TypeVar

import msgspec
from mcap.reader import make_reader

from devices.backends import BackendError
from runtime import keys
from runtime.bus import Bus, Publisher
from runtime.config import (
    BusSection,
    EyetrackerRole,
    HandleRole,
    OptitrackRole,
    PredictorRole,
    ReplaySection,
    RolesSection,
    SessionConfig,
    SessionSection,
    Supervision,
    TrialConfig,
    load_config_json,
    load_config_text,
)
from runtime.messages import GameEvent, Message, SessionControl
from runtime.recording import (
    CONFIG_ATTACHMENT,
    SESSION_METADATA,
    RecordingError,
    read_messages,
    read_metadata,
)
from runtime.role import RoleContext
from runtime.schema import ConfigError

log = logging.getLogger(__name__)

M = TypeVar("M", bound=Message)

#: Longest real-time wait between looks at the stop signal and the launcher's commands.
POLL_S = 0.05
#: Real seconds to wait for the game's ``trial_start`` after ``start_trial`` before using the command.
GAME_START_WAIT_S = 2.0
#: Real seconds a replayed trial lasts beyond the recording's last device sample, so that the roles
#: downstream (fusion, game, recorder) finish with the last samples before the trial ends.
END_MARGIN_REAL_S = 1.0

StartSource = Literal["game", "launcher", "first_sample"]
#: ``blockcopy replay``'s status for a file it cannot replay (as ``stats`` and ``evaluate``).
EXIT_BAD_INPUT = 2

#: The device streams a replay session takes from the recording, with the role section types.
DEVICE_ROLES: dict[tuple[str, str], type[OptitrackRole | EyetrackerRole | HandleRole]] = {
    keys.OPTITRACK_POSE: OptitrackRole,
    keys.EYETRACKER_GAZE: EyetrackerRole,
    keys.HANDLE_EVENTS: HandleRole,
}


class ReplayError(BackendError):
    """A recording that cannot be replayed (missing file, stream or metadata)."""


# --- reading a recording ---------------------------------------------------------------------------


def recorded_topics(path: Path | str) -> list[str]:
    """Every channel topic of a recording."""
    try:
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
    except OSError as err:
        raise ReplayError(f"{path}: cannot read ({err.strerror})") from err
    except Exception as err:  # the mcap reader raises many types on corrupt input
        raise ReplayError(f"{path}: not a readable MCAP file ({type(err).__name__}: {err})") from err
    if summary is None:
        raise ReplayError(f"{path}: the recording has no summary (was it closed?)")
    return sorted({channel.topic for channel in summary.channels.values()})


def topic_for(topics: Iterable[str], role_stream: tuple[str, str]) -> str | None:
    """The topic ending in ``/<role>/<stream>``, or ``None``."""
    suffix = "/" + "/".join(role_stream)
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
    path: Path | str, role_streams: Iterable[tuple[str, str]]
) -> tuple[dict[tuple[str, str], list[Message]], int, StartSource]:
    """The samples of each of ``role_streams`` that the recording has (in ``t_ns`` order), and
    the recorded trial's start (see the module's docstring) and where it came from."""
    topics = recorded_topics(path)
    by_topic = {t: rs for rs in role_streams if (t := topic_for(topics, rs)) is not None}
    game = topic_for(topics, keys.GAME_EVENTS)
    launcher = topic_for(topics, keys.LAUNCHER_EVENTS)
    wanted = [*by_topic, *(t for t in (game, launcher) if t is not None)]
    samples: dict[tuple[str, str], list[Message]] = {rs: [] for rs in by_topic.values()}
    starts: dict[str, int] = {}
    try:
        for rec in read_messages(path, wanted):
            if rec.key in by_topic:
                samples[by_topic[rec.key]].append(rec.message)
            elif getattr(rec.message, "kind", None) == "trial_start":
                starts.setdefault("game" if rec.key == game else "launcher", rec.message.t_ns)
    except RecordingError as err:
        raise ReplayError(str(err)) from err
    for stream in samples.values():
        stream.sort(key=lambda m: m.t_ns)
    if "game" in starts:
        return samples, starts["game"], "game"
    if "launcher" in starts:
        return samples, starts["launcher"], "launcher"
    firsts = [stream[0].t_ns for stream in samples.values() if stream]
    return samples, min(firsts, default=0), "first_sample"


def load_track(path: Path | str, role_stream: tuple[str, str], cls: type[M]) -> RecordedTrack[M]:
    """The samples of ``role_stream`` in the recording at ``path``, and the recording's trial start."""
    samples, start_ns, source = read_trial(path, [role_stream])
    if role_stream not in samples:
        raise ReplayError(
            f"{path}: no channel ending in /{'/'.join(role_stream)}; it has {recorded_topics(path)}"
        )
    typed: list[M] = []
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
            bus.subscribe(ctx.keys.data(*keys.GAME_EVENTS), GameEvent, self._on_event)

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
    try:
        return ctx.controls.get(timeout=timeout_s) if timeout_s > 0 else ctx.controls.get_nowait()
    except queue.Empty:
        return None


def replay_file(ctx: RoleContext, role: str) -> Path:
    section = getattr(ctx.config.roles, role, None)
    replay = getattr(section, "replay", None)
    if not isinstance(replay, ReplaySection) or replay.file is None:
        raise ReplayError(f"{role}: the replay backend needs roles.{role}.replay.file (a recording)")
    path = Path(replay.file)
    if not path.is_file():
        raise ReplayError(f"{role}: roles.{role}.replay.file {str(path)!r} is not a file")
    return path


def replay_stream(ctx: RoleContext, bus: Bus, role_stream: tuple[str, str], cls: type[M]) -> int:
    """The ``replay`` backend: publish ``role_stream``'s recorded samples in every trial started."""
    role = role_stream[0]
    path = replay_file(ctx, role)
    track = load_track(path, role_stream, cls)
    publisher = bus.publisher(*role_stream, cls)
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


# --- blockcopy replay ------------------------------------------------------------------------------


def session_metadata(path: Path | str) -> dict[str, str]:
    """The recording's ``blockcopy.session`` metadata; :class:`ReplayError` for a file that is not
    a readable recording (missing, empty, cut, random bytes, another program's MCAP)."""
    try:
        meta = read_metadata(path)
    except OSError as err:
        raise ReplayError(f"{path}: cannot read ({err.strerror})") from err
    except RecordingError as err:
        raise ReplayError(str(err)) from err
    if SESSION_METADATA not in meta:
        raise ReplayError(f"{path}: no {SESSION_METADATA} metadata: not a blockcopy recording")
    return meta[SESSION_METADATA]


def recorded_config(path: Path | str) -> SessionConfig:
    """The resolved config a recording carries (metadata ``config``, else the attached YAML)."""
    meta = session_metadata(path)
    try:
        if "config" in meta:
            return load_config_json(meta["config"])
        with open(path, "rb") as f:
            for attachment in make_reader(f).iter_attachments():
                if attachment.name == CONFIG_ATTACHMENT:
                    text = attachment.data.decode("utf-8", errors="replace")
                    return load_config_text(text, f"{path}:{CONFIG_ATTACHMENT}")
    except ConfigError as err:
        raise ReplayError(f"{path}: the recording's config: {err}") from err
    except Exception as err:  # the mcap reader raises many types on corrupt input
        raise ReplayError(f"{path}: not a readable MCAP file ({type(err).__name__}: {err})") from err
    raise ReplayError(f"{path}: the recording carries no config (metadata or {CONFIG_ATTACHMENT})")


def recorded_trial(path: Path | str) -> TrialConfig:
    meta = session_metadata(path)
    try:
        return TrialConfig(meta["trial_name"], int(meta["seed"]), meta.get("practice") == "true")
    except (KeyError, ValueError) as err:
        raise ReplayError(f"{path}: {SESSION_METADATA} metadata has no usable trial_name and seed") from err


def recording_span_s(path: Path | str) -> float:
    """Session seconds from the recording's trial start to its last device sample."""
    samples, start_ns, _ = read_trial(path, DEVICE_ROLES)
    ends = [stream[-1].t_ns for stream in samples.values() if stream]
    return max(0.0, (max(ends, default=start_ns) - start_ns) / 1e9)


def replay_roles(roles: RolesSection, path: Path, topics: list[str]) -> RolesSection:
    """The recording's roles with every recorded device a replay of ``path``, no participant, and
    every role started here (``launch: local``); the predictor's model cache is this host's default."""
    changes: dict[str, Any] = {"participant": None}
    for role_stream, section_type in DEVICE_ROLES.items():
        role = role_stream[0]
        section = getattr(roles, role)
        if section is None and topic_for(topics, role_stream) is None:
            continue
        base = section if section is not None else section_type()
        changes[role] = replace(base, backend="replay", replay=ReplaySection(str(path)))
    if roles.predictor is not None:
        changes["predictor"] = replace(roles.predictor, cache_dir=PredictorRole().cache_dir)
    local = replace(roles, **changes)
    started_here: dict[str, Any] = {
        name: replace(section, launch="local")
        for name in local.enabled()
        if isinstance(section := getattr(local, name), Supervision)
    }
    return replace(local, **started_here)


def replay_config(
    file: Path | str,
    speed: float,
    session_id: str | None = None,
    connect: list[str] | None = None,
    screenshot: str | None = None,
) -> SessionConfig:
    """The session that replays the trial recorded in ``file`` at ``speed`` times real time.

    The recording says what to replay (screen, robot, game rules, roles), never where to write or
    what to bind: a file someone sends you is not trusted with that. The output directory is
    ``session.output_dir``'s default (``blockcopy replay --out`` overrides it), the screenshot is
    ``screenshot`` (none by default), and the bus is this host's default (a free loopback port, no
    multicast scouting, no security section) connected to ``connect``.
    """
    path = Path(file).resolve()
    config = recorded_config(path)
    topics = recorded_topics(path)
    span_s = recording_span_s(path)
    session = replace(
        config.session,
        session_id=session_id,
        time_scale=speed,
        trials=[recorded_trial(path)],
        duration_s=span_s + END_MARGIN_REAL_S * speed,
        output_dir=SessionSection().output_dir,
    )
    game = replace(config.game, screenshot=screenshot)
    bus = BusSection(connect=list(connect or []))
    roles = replay_roles(config.roles, path, topics)
    built = replace(config, session=session, game=game, bus=bus, roles=roles)
    # The typed constructor checks every value (speed's range, the session id) as for a file.
    checked = load_config_json(json.dumps(built.to_plain()))
    return replace(checked, source=f"replay of {path}")


def replay_main(
    file: Path,
    speed: float,
    session_id: str | None = None,
    connect: list[str] | None = None,
    *,
    out_dir: Path | None = None,
    screenshot: Path | None = None,
    view: bool | None = False,
) -> int:
    """``blockcopy replay FILE --speed N``: run the replay session; 0 when its trial completed, 2
    (with the reason logged) when FILE cannot be replayed."""
    from runtime.launcher import Launcher

    try:
        config = replay_config(file, speed, session_id, connect, str(screenshot) if screenshot else None)
    except (ReplayError, ConfigError) as err:
        log.error("replay: %s", err)
        return EXIT_BAD_INPUT
    launcher = Launcher(config, out_dir=out_dir, view=view)
    log.info("replaying %s at %g× as session %s", file, speed, launcher.session_id)
    result = launcher.run()
    for failure in result.failures:
        log.error("%s", failure)
    print(f"replay session {launcher.session_id}: {result.completed_trials}/1 trials")
    print(f"recordings in {result.session_dir}")
    for path in result.recordings:
        print(f"  {path}")
    return result.exit_code
