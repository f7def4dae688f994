"""The session config: YAML → typed, validated, frozen objects with defaults.

``load_config(path, overrides)`` is the only way in; ``docs/configuration.md`` documents every key.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from runtime.config_checks import check_bus, check_security_files
from runtime.endpoints import connect_problem, listen_problem
from runtime.geometry import GeometryError, Pose, RobotGeometry, Screen, quat_to_matrix
from runtime.schema import (
    ConfigError,
    Located,
    build_dataclass,
    located_from_plain,
    located_to_plain,
    parse_yaml,
    to_plain,
)
from runtime.security import SecuritySection
from runtime.streams import ROLES

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

ROLE_NAMES = tuple(r.name for r in ROLES)  # runtime/streams.py declares the roles
#: Default roles when a config has no ``roles:`` section (the predictor is opt-in).
DEFAULT_ROLES = ("recorder", "game", "optitrack", "eyetracker", "handle", "fusion", "participant")
#: Bytes a config file may have (the shipped ones have under 2 kB).
MAX_CONFIG_BYTES = 1 << 20

OPTITRACK_BACKENDS = ("simulated", "natnet", "mouse", "replay")
EYETRACKER_BACKENDS = ("simulated", "tobii", "mouse", "replay")
HANDLE_BACKENDS = ("simulated", "serial", "keyboard", "replay")


def doc(text: str, **bounds: Any) -> dict[str, Any]:
    return {"doc": text, **bounds}


@dataclass(frozen=True)
class TrialConfig:
    name: str = field(metadata=doc("file-name-safe trial name"))
    seed: int = field(metadata=doc("seed of the pattern, stock and simulated behaviour", ge=0, le=2**63 - 1))
    practice: bool = field(default=False, metadata=doc("a practice trial (recorded, marked practice)"))
    condition: Literal["off", "obey", "rebel", "random"] | None = field(
        default=None,
        metadata=doc(
            "the assistance policy of this trial (a study design's condition); default: robot.assist.policy"
        ),
    )

    def __post_init__(self) -> None:
        if not self.name or not all(c.isalnum() or c in "-_" for c in self.name):
            raise ValueError(f"trial name {self.name!r} must be letters, digits, '-' or '_'")


def default_trials() -> list[TrialConfig]:
    return [
        TrialConfig("practice", 1, practice=True),
        TrialConfig("trial1", 2),
        TrialConfig("trial2", 3),
        TrialConfig("trial3", 4),
    ]


@dataclass(frozen=True)
class SessionSection:
    study: str = field(default="blockcopy", metadata=doc("study name, written into every recording"))
    participant: str = field(default="P00", metadata=doc("participant pseudonym (never a real name)"))
    session_id: str | None = field(default=None, metadata=doc("key-safe session id; default: generated"))
    output_dir: str = field(default="recordings", metadata=doc("where recordings go (relative to cwd)"))
    time_scale: float = field(default=1.0, metadata=doc("run N times faster than real time", gt=0, le=100))
    adaptive_time_scale: bool = field(
        default=True,
        metadata=doc(
            "with the simulated participant: lower the time scale (to 1 at least) while the live loop"
            " falls behind on a loaded machine, and raise it back (runtime/pace.py)"
        ),
    )
    duration_s: float | None = field(
        default=None,
        metadata=doc("session length in session seconds, for sessions without a game", gt=0, le=86400),
    )
    first_trial_after_s: float = field(
        default=0.0,
        metadata=doc(
            "session seconds the session clock reads before the first trial starts (a replay sets it to"
            " how long its recording ran before the trial, so no replayed sample is stamped before 0)",
            ge=0,
            le=3600,
        ),
    )
    trials: list[TrialConfig] = field(
        default_factory=default_trials, metadata=doc("trials in order", min_items=1)
    )
    startup_timeout_s: float = field(
        default=30.0,
        metadata=doc(
            "real seconds a start-up may stand still: no role reporting or getting ready, no role that"
            " has not yet reported using CPU (docs/supervision.md)",
            gt=0,
            le=3600,
        ),
    )
    hang_timeout_s: float = field(
        default=1.0,
        metadata=doc(
            "real seconds: a stopped process silent this long, or a main loop silent 5x this long"
            " (at least 5 s, plus an allowance for load), is hung (docs/supervision.md)",
            gt=0,
            le=3600,
        ),
    )
    trial_timeout_s: float = field(
        default=900.0,
        metadata=doc("session seconds without a placement after which a trial is abandoned", gt=0, le=86400),
    )

    def __post_init__(self) -> None:
        if (
            not self.participant
            or len(self.participant) > 32
            or not all(c.isalnum() or c in "-_" for c in self.participant)
        ):
            raise ValueError(
                f"participant {self.participant!r} must be a pseudonym of 1-32 letters, digits, '-' or '_'"
                " (it names files and keys; never use a real name)"
            )
        if self.session_id is not None and not all(c.isalnum() or c in "-_" for c in self.session_id):
            raise ValueError(f"session_id {self.session_id!r} must be letters, digits, '-' or '_'")
        names = [t.name for t in self.trials]
        if len(set(names)) != len(names):
            raise ValueError(f"trial names must be unique, got {names}")


_NONZERO = "length 1e-6 to 1e6"


def _direction_problem(v: Vec3) -> str | None:
    if 1e-6 <= float(np.linalg.norm(v)) <= 1e6:  # beyond 1e154 the length itself overflows
        return None
    return f"got {list(v)}: a direction of length {float(np.linalg.norm(v)):.3g}; allowed: length 1e-6 to 1e6"


def _within(limit: float, unit: str) -> Callable[[Vec3], str | None]:
    """A position's ``check``: every coordinate within ±``limit`` (a lab, not a planet)."""

    def problem(v: Vec3) -> str | None:
        if all(abs(c) <= limit for c in v):
            return None
        return f"got {list(v)}; allowed: coordinates within ±{limit:g} {unit}"

    return problem


def _rotation_problem(q: Quat) -> str | None:
    try:
        quat_to_matrix(q)
    except GeometryError:
        return f"got {list(q)}: no rotation; allowed: a non-zero quaternion (x, y, z, w)"
    return None


@dataclass(frozen=True)
class ScreenPose:
    origin_m: Vec3 = field(
        default=(-0.4428, 1.4, 0.0),
        metadata=doc(
            "top-left corner of the active area in the mocap frame",
            check=_within(1000, "m"),
            allowed="within ±1000",
        ),
    )
    x_axis: Vec3 = field(
        default=(1.0, 0.0, 0.0),
        metadata=doc("screen right, in the mocap frame", check=_direction_problem, allowed=_NONZERO),
    )
    y_axis: Vec3 = field(
        default=(0.0, -1.0, 0.0),
        metadata=doc("screen down, in the mocap frame", check=_direction_problem, allowed=_NONZERO),
    )

    def __post_init__(self) -> None:
        try:  # fusion builds the same screen: fail here, not 7 s into a session
            Screen.build(1.0, 1.0, self.origin_m, self.x_axis, self.y_axis)
        except GeometryError as err:
            raise ValueError(f"{err}; allowed: x_axis and y_axis at an angle") from err


@dataclass(frozen=True)
class ScreenSection:
    width_mm: float = field(default=885.6, metadata=doc("active area width (40-inch 16:9)", gt=0))
    height_mm: float = field(default=498.1, metadata=doc("active area height", gt=0))
    width_px: int = field(default=1920, metadata=doc("horizontal resolution", ge=64, le=16384))
    height_px: int = field(default=1080, metadata=doc("vertical resolution", ge=64, le=16384))
    pose: ScreenPose = field(default_factory=ScreenPose, metadata=doc("the screen in the mocap frame"))


ASSIST_POLICIES = ("off", "obey", "rebel", "random")
AssistPolicyName = Literal["off", "obey", "rebel", "random"]


@dataclass(frozen=True)
class AssistSection:
    """The handheld robot's actuated tip and the policy the ``assist`` role drives it with."""

    policy: AssistPolicyName = field(
        default="off",
        metadata=doc(
            "off: the tip stays where the hand holds it; obey: go for the predicted candidate; "
            "rebel: for the most probable other one; random: a random valid one, on obey's schedule"
        ),
    )
    threshold: float = field(
        default=0.5, metadata=doc("act once the predicted candidate's probability reaches this", ge=0, le=1)
    )
    dwell_s: float = field(
        default=0.2,
        metadata=doc(
            "the same candidate must stay predicted above the threshold this long (session s)", ge=0, le=10
        ),
    )
    reach_mm: float = field(
        default=80.0, metadata=doc("how far the tip can move from where the hand holds it", gt=0, le=300)
    )
    speed_mm_s: float = field(
        default=400.0, metadata=doc("the tip's top speed relative to the hand", gt=0, le=5000)
    )
    latency_ms: float = field(
        default=30.0,
        metadata=doc("from a command reaching the robot to its tip starting to move", ge=0, le=2000),
    )
    seed: int = field(default=0, metadata=doc("seed of the random policy's choices", ge=0, le=2**63 - 1))


@dataclass(frozen=True)
class DesignSection:
    """A within-participant study design: every participant plays every condition, in an order
    counterbalanced over participants; ``blockcopy run`` builds the session's trials from it."""

    conditions: list[AssistPolicyName] = field(
        default_factory=lambda: ["off", "obey", "rebel", "random"],
        metadata=doc("the assistance policies compared", min_items=1),
    )
    order: Literal["latin_square", "listed"] = field(
        default="latin_square",
        metadata=doc("latin_square: a balanced Latin square over the participants; listed: as written"),
    )
    participants: list[str] = field(
        default_factory=list,
        metadata=doc("the study's pseudonyms in enrolment order: the n-th takes row n of the square"),
    )
    trials_per_condition: int = field(
        default=2, metadata=doc("trials in each condition's block", ge=1, le=100)
    )
    practice: bool = field(default=True, metadata=doc("a practice trial without assistance first"))
    seed: int = field(
        default=1, metadata=doc("seed of the first trial (each next trial adds one)", ge=0, le=2**62)
    )


@dataclass(frozen=True)
class RobotSection:
    tip_m: Vec3 = field(
        default=(0.0, 0.0, -0.18),
        metadata=doc("tip in the robot body frame (m)", check=_within(10, "m"), allowed="within ±10"),
    )
    tracker_position_m: Vec3 = field(
        default=(0.0, 0.06, -0.05),
        metadata=doc(
            "eye tracker origin in the body frame (m)", check=_within(10, "m"), allowed="within ±10"
        ),
    )
    tracker_orientation_xyzw: Quat = field(
        default=(0.0, 1.0, 0.0, 0.0),
        metadata=doc(
            "eye tracker frame in the body frame (faces the user)",
            check=_rotation_problem,
            allowed="not all zero",
        ),
    )
    assist: AssistSection | None = field(
        default=None, metadata=doc("the actuated tip and its assistance policy (none: the tip cannot move)")
    )


@dataclass(frozen=True)
class GameSection:
    rows: int = field(default=4, metadata=doc("pattern rows", ge=1, le=8))
    cols: int = field(default=6, metadata=doc("pattern columns", ge=1, le=12))
    pre_completed: int = field(default=5, metadata=doc("pattern cells complete at the start", ge=0))
    gripper_s: float = field(default=1.3, metadata=doc("gripper close / open time", gt=0, le=10))
    pick_radius_mm: float = field(default=45.0, metadata=doc("tip-to-piece distance to pick", gt=0))
    place_radius_mm: float = field(default=35.0, metadata=doc("tip-to-cell distance to place", gt=0))
    cell_mm: float = field(default=65.0, metadata=doc("size of a pattern cell and a stock piece", gt=0))
    max_tip_distance_mm: float = field(default=150.0, metadata=doc("tip-to-screen distance limit", gt=0))
    state_rate_hz: float = field(default=60.0, metadata=doc("game state publish rate", ge=30, le=240))
    show_prediction: bool = field(default=False, metadata=doc("highlight the predicted target"))
    display: Literal["auto", "window", "offscreen"] = field(
        default="auto", metadata=doc("auto: a window when a display exists, else offscreen")
    )
    fps: float = field(default=30.0, metadata=doc("render rate (real time)", gt=0, le=240))
    screenshot: str | None = field(default=None, metadata=doc("write a PNG of the last frame here"))

    def __post_init__(self) -> None:
        n = self.rows * self.cols
        if n % 4:
            raise ValueError(f"rows × cols = {n} must be a multiple of 4 (an even count of the 4 types)")
        if self.pre_completed >= n:
            raise ValueError(f"pre_completed {self.pre_completed} must be below the {n} cells")


@dataclass(frozen=True)
class NatNetSection:
    mode: Literal["unicast", "multicast"] = field(default="unicast", metadata=doc("NatNet connection"))
    server: str = field(default="127.0.0.1", metadata=doc("Motive's address"))
    command_port: int = field(default=1510, metadata=doc("server command port", ge=1, le=65535))
    data_port: int = field(
        default=1511,
        metadata=doc(
            "unicast: local data port (0: any free port); multicast: group port (0: as announced)",
            ge=0,
            le=65535,
        ),
    )
    multicast_group: str = field(default="239.255.42.99", metadata=doc("multicast group"))
    interface: str = field(default="0.0.0.0", metadata=doc("local interface address"))
    local_address: str = field(default="127.0.0.1", metadata=doc("local address for unicast"))
    keepalive_s: float = field(default=1.0, metadata=doc("unicast keep-alive period (real s)", gt=0, le=60))


@dataclass(frozen=True)
class ReplaySection:
    file: str | None = field(default=None, metadata=doc("recording (MCAP) to take the samples from"))


@dataclass(frozen=True)
class Supervision:
    """How the launcher treats a role that dies or hangs (every role section has these keys)."""

    restart: Literal["never", "on-failure"] = field(
        default="never", metadata=doc("restart the role when it dies or hangs")
    )
    max_restarts: int = field(default=3, metadata=doc("restarts allowed per session", ge=0, le=100))
    backoff_s: float = field(
        default=0.5, metadata=doc("real seconds before a restart, doubled each time", ge=0, le=60)
    )
    launch: Literal["local", "remote"] = field(
        default="local",
        metadata=doc("local: the launcher starts it; remote: `blockcopy join` starts it on another PC"),
    )


class ReplayCheck:
    """A device role whose ``backend: replay`` needs ``replay.file``."""

    backend: str
    replay: ReplaySection

    def __post_init__(self) -> None:
        if self.backend == "replay" and not self.replay.file:
            raise ValueError("backend replay needs replay.file (the recording to take the samples from)")


@dataclass(frozen=True)
class OptitrackRole(ReplayCheck, Supervision):
    backend: str = field(default="simulated", metadata=doc("device backend", choices=OPTITRACK_BACKENDS))
    rate_hz: float = field(default=120.0, metadata=doc("frame rate (simulated)", gt=0, le=1000))
    rigid_body: str | int = field(default="robot", metadata=doc("rigid body name or id to publish"))
    transport: Literal["direct", "natnet"] = field(
        default="direct", metadata=doc("simulated only: natnet sends real NatNet UDP to our client")
    )
    natnet: NatNetSection = field(default_factory=NatNetSection, metadata=doc("NatNet client settings"))
    replay: ReplaySection = field(default_factory=ReplaySection, metadata=doc("replay settings"))


@dataclass(frozen=True)
class EyetrackerRole(ReplayCheck, Supervision):
    backend: str = field(default="simulated", metadata=doc("device backend", choices=EYETRACKER_BACKENDS))
    rate_hz: float = field(default=75.0, metadata=doc("sample rate (simulated)", gt=0, le=2000))
    replay: ReplaySection = field(default_factory=ReplaySection, metadata=doc("replay settings"))


@dataclass(frozen=True)
class SerialSection:
    port: str = field(default="/dev/ttyACM0", metadata=doc("serial port or pyserial URL"))
    baud: int = field(default=115200, metadata=doc("baud rate", gt=0))


@dataclass(frozen=True)
class HandleRole(ReplayCheck, Supervision):
    backend: str = field(default="simulated", metadata=doc("device backend", choices=HANDLE_BACKENDS))
    serial: SerialSection = field(default_factory=SerialSection, metadata=doc("serial settings"))
    replay: ReplaySection = field(default_factory=ReplaySection, metadata=doc("replay settings"))


@dataclass(frozen=True)
class ParticipantRole(Supervision):
    profile: str = field(default="default", metadata=doc("behaviour profile: default, people or a YAML path"))
    seed: int = field(default=0, metadata=doc("seed of this person's drawn traits", ge=0, le=2**63 - 1))
    eye_position_mm: Vec3 = field(
        default=(442.8, 300.0, 650.0),
        metadata=doc(
            "the eyes in screen mm (z: distance from the screen)",
            check=_within(1e5, "mm"),
            allowed="within ±1e5",
        ),
    )


@dataclass(frozen=True)
class PlainRole(Supervision):
    """A role with no settings beyond being run and supervised."""


@dataclass(frozen=True)
class PredictorRole(Supervision):
    model: str = field(default="auto", metadata=doc("model directory, or auto: train and cache one"))
    scorer: Literal["svm", "boost", "joint"] = field(
        default="joint",
        metadata=doc(
            "the trained model that scores live: joint (ours, the most accurate and calibrated),"
            " svm (the paper's) or boost (docs/predictor.md)"
        ),
    )
    cache_dir: str = field(default=".cache/blockcopy", metadata=doc("where model: auto is cached"))


def _host_problem(text: str) -> str | None:
    if not text or len(text) > 253 or any(c.isspace() or c in "/@" for c in text):
        return f"got {text[:80]!r}: not a host; allowed: a host name or IP address (no port, no scheme)"
    return None


@dataclass(frozen=True)
class ViewerRole(Supervision):
    """The live view: the session over Foxglove's WebSocket protocol (viewer/role.py)."""

    host: str = field(
        default="127.0.0.1",
        metadata=doc(
            "address to serve on (loopback by default; 0.0.0.0: every interface)",
            check=_host_problem,
            allowed="a host name or IP address",
        ),
    )
    port: int = field(default=8765, metadata=doc("WebSocket port (0: a free port)", ge=0, le=65535))
    raw: bool = field(default=True, metadata=doc("serve every data channel too, not only the scene channels"))


@dataclass(frozen=True)
class RolesSection:
    recorder: PlainRole | None = None
    game: PlainRole | None = None
    optitrack: OptitrackRole | None = None
    eyetracker: EyetrackerRole | None = None
    handle: HandleRole | None = None
    fusion: PlainRole | None = None
    participant: ParticipantRole | None = None
    predictor: PredictorRole | None = None
    assist: PlainRole | None = None
    viewer: ViewerRole | None = None

    def enabled(self) -> list[str]:
        return [name for name in ROLE_NAMES if getattr(self, name) is not None]

    def replayed_from(self) -> str | None:
        """The recording the device roles replay, if any does."""
        for role in (self.optitrack, self.eyetracker, self.handle):
            if role is not None and role.backend == "replay":
                return role.replay.file
        return None

    def supervision(self, name: str) -> Supervision:
        section = getattr(self, name, None)
        return section if isinstance(section, Supervision) else Supervision()


def default_roles() -> RolesSection:
    return RolesSection(
        recorder=PlainRole(),
        game=PlainRole(),
        optitrack=OptitrackRole(),
        eyetracker=EyetrackerRole(),
        handle=HandleRole(),
        fusion=PlainRole(),
        participant=ParticipantRole(),
    )


@dataclass(frozen=True)
class BusSection:
    listen: str = field(
        default="tcp/127.0.0.1:0",
        metadata=doc(
            "the session router's endpoint (port 0: a free port)",
            check=listen_problem,
            allowed="`tcp/` or `tls/` host:port",
        ),
    )
    connect: list[str] = field(
        default_factory=list,
        metadata=doc(
            "more endpoints to connect to", check=connect_problem, allowed="`tcp/` or `tls/` host:port"
        ),
    )
    multicast_scouting: bool = field(default=False, metadata=doc("zenoh multicast discovery"))
    security: SecuritySection | None = field(
        default=None, metadata=doc("TLS, authentication and access control (docs/deployment.md)")
    )


@dataclass(frozen=True)
class SessionConfig:
    session: SessionSection = field(default_factory=SessionSection)
    screen: ScreenSection = field(default_factory=ScreenSection)
    robot: RobotSection = field(default_factory=RobotSection)
    game: GameSection = field(default_factory=GameSection)
    roles: RolesSection = field(default_factory=default_roles)
    bus: BusSection = field(default_factory=BusSection)
    design: DesignSection | None = field(
        default=None, metadata=doc("conditions and their counterbalanced order (replaces session.trials)")
    )
    source: str = field(default="<defaults>", compare=False, metadata=doc("internal"))

    def to_plain(self) -> dict[str, Any]:
        """Plain values; roles that do not run are left out, as in a config file (where a role
        listed without settings runs with its defaults)."""
        plain = to_plain(self)
        plain.pop("source", None)
        plain["roles"] = {k: v for k, v in plain["roles"].items() if v is not None}
        # What a session without assistance leaves out, so its recordings stay as they were.
        if plain["robot"].get("assist") is None:
            plain["robot"].pop("assist", None)
        if plain.get("design") is None:
            plain.pop("design", None)
        for trial in plain["session"]["trials"]:
            if trial.get("condition") is None:
                trial.pop("condition", None)
        return dict(plain)

    def condition(self, trial: int) -> AssistPolicyName:
        """The assistance policy of trial ``trial`` (its condition, else ``robot.assist.policy``)."""
        trials = self.session.trials
        own = trials[trial].condition if 0 <= trial < len(trials) else None
        if own is not None:
            return own
        return self.robot.assist.policy if self.robot.assist is not None else "off"

    def recording_extra(self, trial: int) -> dict[str, str]:
        """What a trial's recording adds to its session record: its ``condition`` (assistance
        policy), when the session has a robot that can assist or a study design."""
        if self.robot.assist is None and self.design is None:
            return {}
        return {"condition": self.condition(trial)}

    @property
    def assisted(self) -> bool:
        """Whether any trial runs with a policy other than ``off``."""
        return any(self.condition(i) != "off" for i in range(len(self.session.trials)))

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_plain(), sort_keys=False)

    def to_json(self) -> str:
        return json.dumps(self.to_plain(), sort_keys=True)


def _apply_override(tree: Located, override: str) -> None:
    if "=" not in override:
        raise ConfigError("--set", None, override, "expected path.to.key=value")
    path, raw = override.split("=", 1)
    try:
        value = located_to_plain(parse_yaml(raw, "--set")) if raw.strip() else raw
    except ConfigError as err:
        raise ConfigError("--set", None, path, f"value {raw[:80]!r}: {err.problem}") from err
    parts = path.split(".")
    node = tree
    for i, part in enumerate(parts[:-1]):
        if not isinstance(node.value, dict):
            raise ConfigError("--set", None, ".".join(parts[: i + 1]), "is not a mapping")
        node = node.value.setdefault(part, Located({}, None))
        if node.value is None:
            node.value = {}
    if not isinstance(node.value, dict):
        raise ConfigError("--set", None, path, "parent is not a mapping")
    node.value[parts[-1]] = located_from_plain(value, origin="--set")


def load_config_text(text: str, source: str, overrides: list[str] | tuple[str, ...] = ()) -> SessionConfig:
    """Validate a session config's YAML text; raise :class:`ConfigError` (one line) on any fault."""
    return _load(text, source, overrides)[0]


def _load(text: str, source: str, overrides: list[str] | tuple[str, ...]) -> tuple[SessionConfig, Located]:
    """The config and the located tree it was built from (for checks that name a key's line)."""
    tree = parse_yaml(text, source)
    if not isinstance(tree.value, dict):
        raise ConfigError(source, tree.line, "", "the config must be a mapping of sections")
    if "roles" not in tree.value:
        tree.value["roles"] = located_from_plain({name: {} for name in DEFAULT_ROLES})
    roles = tree.value["roles"]
    if isinstance(roles.value, dict):
        for _name, loc in roles.value.items():
            if loc.value is None:
                loc.value = {}
    for ov in overrides:
        _apply_override(tree, ov)
    config = build_dataclass(SessionConfig, tree.value, source, "", tree.line)
    check_bus(config.bus.listen, config.bus.connect, config.bus.security, tree, source)
    if config.design is not None:
        config = _designed(config, tree, source)
    _check_assist(config, tree, source)
    return replace(config, source=source), tree


def _line(tree: Located, path: str) -> int | None:
    node: Located | None = tree
    for part in path.split("."):
        if node is None or not isinstance(node.value, dict) or part not in node.value:
            break
        node = node.value[part]
    return node.line if node is not None else tree.line


def _designed(config: SessionConfig, tree: Located, source: str) -> SessionConfig:
    """The config with ``session.trials`` made from its ``design`` for its participant."""
    design = config.design
    assert design is not None
    who = config.session.participant
    if who not in design.participants:
        listed = ", ".join(repr(p) for p in design.participants) or "none listed"
        raise ConfigError(
            source,
            _line(tree, "design.participants"),
            "session.participant",
            f"{who!r} is not in the design's participants; allowed: {listed}",
        )
    return with_design_trials(config, design.participants.index(who))


def with_design_trials(config: SessionConfig, participant_index: int) -> SessionConfig:
    """``session.trials`` from the design, in participant ``participant_index``'s condition order
    (the design's participants, or a batch study's simulated ones, counted from 0)."""
    from runtime.design import condition_order

    design = config.design
    assert design is not None
    order = condition_order(design.conditions, participant_index, design.order == "latin_square")
    seed = design.seed
    trials = []
    if design.practice:
        trials.append(TrialConfig("practice", seed, practice=True, condition="off"))
        seed += 1
    for condition in order:
        for k in range(design.trials_per_condition):
            trials.append(TrialConfig(f"{condition}{k + 1}", seed, condition=condition))
            seed += 1
    return replace(config, session=replace(config.session, trials=trials))


def _check_assist(config: SessionConfig, tree: Located, source: str) -> None:
    """A policy other than ``off`` needs the roles it reads and the one that acts."""
    if not config.assisted:
        return
    path = "robot.assist.policy" if config.design is None else "design.conditions"
    if config.robot.assist is None:
        raise ConfigError(
            source, _line(tree, path), "robot.assist", "trials with assistance need a robot.assist section"
        )
    for role in ("predictor", "assist", "game"):
        if getattr(config.roles, role) is None:
            raise ConfigError(
                source,
                _line(tree, path),
                f"roles.{role}",
                f"assistance ({path}) needs the {role} role; allowed: add roles.{role}, or policy 'off'",
            )


def local_roles(config: SessionConfig) -> list[str]:
    """The processes ``blockcopy run`` starts on this host that join the bus: the launcher and every
    enabled role not left to another PC (``launch: remote``)."""
    roles = config.roles
    return ["launcher", *(r for r in roles.enabled() if roles.supervision(r).launch == "local")]


def read_config_file(path: Path) -> str:
    """A config file's text: at most :data:`MAX_CONFIG_BYTES`, UTF-8 (a bad byte names its line)."""
    try:
        with path.open("rb") as f:
            data = f.read(MAX_CONFIG_BYTES + 1)
    except OSError as err:
        raise ConfigError(str(path), None, "", f"cannot read ({err.strerror})") from err
    if len(data) > MAX_CONFIG_BYTES:
        raise ConfigError(str(path), None, "", f"more than {MAX_CONFIG_BYTES} bytes; allowed: at most 1 MiB")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        raise ConfigError(
            str(path),
            line,
            "",
            f"byte {data[err.start]:#04x} is not UTF-8 text; allowed: UTF-8 (comments too)",
        ) from err


def load_config(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> SessionConfig:
    """Load and validate a session config file for ``blockcopy run`` on this host; raise
    :class:`ConfigError` (one line) on any fault, the security files it names included."""
    p = Path(path)
    config, tree = _load(read_config_file(p), str(p), overrides)
    check_security_files(config.bus.security, local_roles(config), tree, str(p))
    return config


def load_config_json(text: str) -> SessionConfig:
    """A resolved config as the launcher hands it to roles (JSON of ``to_plain``)."""
    try:
        tree = located_from_plain(json.loads(text))
    except (ValueError, RecursionError) as err:  # RecursionError: nested deeper than Python's stack
        raise ConfigError("<resolved>", None, "", f"not a resolved config ({type(err).__name__})") from err
    if not isinstance(tree.value, dict):
        raise ConfigError("<resolved>", None, "", f"got {type(tree.value).__name__}; expected a mapping")
    return build_dataclass(SessionConfig, tree.value, "<resolved>", "", None)


def screen_geometry(config: SessionConfig) -> Screen:
    """The configured screen as geometry."""
    s = config.screen
    return Screen.build(s.width_mm, s.height_mm, s.pose.origin_m, s.pose.x_axis, s.pose.y_axis)


def robot_geometry(config: SessionConfig) -> RobotGeometry:
    """The configured robot (tip and eye-tracker mount) as geometry."""
    r = config.robot
    return RobotGeometry(
        np.asarray(r.tip_m), Pose.from_quat(r.tracker_position_m, r.tracker_orientation_xyzw)
    )
