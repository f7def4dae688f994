"""``blockcopy replay FILE.mcap [--speed N]``: a session whose device roles are replay backends of
FILE (:func:`devices.replay.replay_stream`), built from the config the recording carries (its
metadata, else its ``config.yaml`` attachment) with the recorded trial (name, seed) as the only
trial, no simulated participant, ``time_scale`` N, and ``duration_s`` the recording's length plus
1 s of real time: every recorded sample is replayed and the roles downstream (fusion, game,
predictor, recorder) finish with the last ones before the trial ends. The game plays the trial again
from the same seed and the same tip and handle events, so it makes the same picks and places: the
game and fusion combine their input streams by ``t_ns``, not by arrival order
(``docs/devices-manual-replay.md``).
"""

from __future__ import annotations

import json
import logging
from dataclasses import replace
from pathlib import Path
from typing import Any

from mcap.reader import make_reader

from devices.replay import ReplayError, read_trial, recorded_topics, topic_for
from runtime import keys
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
from runtime.recording import (
    CONFIG_ATTACHMENT,
    SESSION_METADATA,
    RecordingError,
    SessionMetadata,
    read_session_metadata,
)
from runtime.schema import ConfigError
from runtime.streams import Stream

log = logging.getLogger(__name__)

#: Real seconds a replayed trial lasts beyond the recording's last device sample, so that the roles
#: downstream (fusion, game, recorder) finish with the last samples before the trial ends.
END_MARGIN_REAL_S = 1.0
#: ``blockcopy replay``'s status for a file it cannot replay (as ``stats`` and ``evaluate``).
EXIT_BAD_INPUT = 2

#: The device streams a replay session takes from the recording, with the role section types.
DEVICE_ROLES: dict[Stream[Any], type[OptitrackRole | EyetrackerRole | HandleRole]] = {
    keys.OPTITRACK_POSE: OptitrackRole,
    keys.EYETRACKER_GAZE: EyetrackerRole,
    keys.HANDLE_EVENTS: HandleRole,
}


def session_metadata(path: Path | str) -> SessionMetadata:
    """The recording's ``blockcopy.session`` metadata; :class:`ReplayError` for a file that is not
    a readable recording (missing, empty, cut, random bytes, another program's MCAP)."""
    try:
        return read_session_metadata(path)
    except OSError as err:
        raise ReplayError(f"{path}: cannot read ({err.strerror})") from err
    except RecordingError as err:
        raise ReplayError(str(err)) from err


def recorded_config(path: Path | str) -> SessionConfig:
    """The resolved config a recording carries (metadata ``config``, else the attached YAML)."""
    meta = session_metadata(path)
    try:
        if meta.config:
            return load_config_json(meta.config)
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
        if not meta.trial_name or meta.seed is None:
            raise ValueError("no trial_name or seed")
        return TrialConfig(meta.trial_name, meta.seed, meta.practice)
    except ValueError as err:
        raise ReplayError(f"{path}: {SESSION_METADATA} metadata has no usable trial_name and seed") from err


def recording_span_s(path: Path | str) -> tuple[float, float]:
    """Session seconds from the recording's first device sample to its trial start (the lead), and
    from the trial start to its last device sample."""
    samples, start_ns, _ = read_trial(path, DEVICE_ROLES)
    firsts = [stream[0].t_ns for stream in samples.values() if stream]
    ends = [stream[-1].t_ns for stream in samples.values() if stream]
    lead_s = max(0.0, (start_ns - min(firsts, default=start_ns)) / 1e9)
    return lead_s, max(0.0, (max(ends, default=start_ns) - start_ns) / 1e9)


def replay_roles(roles: RolesSection, path: Path, topics: list[str]) -> RolesSection:
    """The recording's roles with every recorded device a replay of ``path``, no participant, and
    every role started here (``launch: local``); the predictor's model cache is this host's default."""
    changes: dict[str, Any] = {"participant": None}
    for role_stream, section_type in DEVICE_ROLES.items():
        role = role_stream.role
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
    lead_s, span_s = recording_span_s(path)
    session = replace(
        config.session,
        session_id=session_id,
        time_scale=speed,
        trials=[recorded_trial(path)],
        duration_s=span_s + END_MARGIN_REAL_S * speed,
        first_trial_after_s=lead_s + END_MARGIN_REAL_S * speed,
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
