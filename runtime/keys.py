"""Every zenoh key expression of a session, built here and nowhere else.

Data:    ``bc/<session>/<role>/<stream>``. Control: ``bc/<session>/@<what>/...``. Because ``@`` chunks
are verbatim in zenoh, ``bc/<session>/**`` matches data keys only and never control traffic.
"""

from __future__ import annotations

from dataclasses import dataclass

ROOT = "bc"


def _check_chunk(chunk: str, what: str) -> str:
    if not chunk or any(c in chunk for c in "/*$?#@ ") or chunk.startswith("@"):
        raise ValueError(f"{what} {chunk!r} is not a valid key chunk (letters, digits, '-', '_', '.')")
    return chunk


@dataclass(frozen=True)
class SessionKeys:
    """The key expressions of one session."""

    session: str

    def __post_init__(self) -> None:
        _check_chunk(self.session, "session id")

    @property
    def prefix(self) -> str:
        return f"{ROOT}/{self.session}"

    def data(self, role: str, stream: str) -> str:
        return f"{self.prefix}/{_check_chunk(role, 'role')}/{_check_chunk(stream, 'stream')}"

    @property
    def all_data(self) -> str:
        return f"{self.prefix}/**"

    def status(self, role: str) -> str:
        return f"{self.prefix}/@status/{_check_chunk(role, 'role')}"

    @property
    def all_status(self) -> str:
        return f"{self.prefix}/@status/*"

    def alive(self, role: str) -> str:
        return f"{self.prefix}/@alive/{_check_chunk(role, 'role')}"

    @property
    def all_alive(self) -> str:
        return f"{self.prefix}/@alive/*"

    @property
    def control(self) -> str:
        return f"{self.prefix}/@control"

    @property
    def clock(self) -> str:
        """The launcher's clock queryable: replies with its host time in ns."""
        return f"{self.prefix}/@clock"

    def role_of(self, key: str) -> str:
        """The role chunk of a data or control key of this session."""
        parts = key.split("/")
        if len(parts) < 3 or parts[0] != ROOT or parts[1] != self.session:
            raise ValueError(f"key {key!r} is not under {self.prefix}")
        return parts[-1] if parts[2].startswith("@") else parts[2]


# Well-known (role, stream) pairs and the message type each carries. docs/protocol.md lists them.
OPTITRACK_POSE = ("optitrack", "pose")
EYETRACKER_GAZE = ("eyetracker", "gaze")
HANDLE_EVENTS = ("handle", "events")
FUSION_GAZE = ("fusion", "gaze")
FUSION_TIP = ("fusion", "tip")
GAME_STATE = ("game", "state")
GAME_EVENTS = ("game", "events")
GAME_POINTER = ("game", "pointer")  # manual play: the game window's pointer, buttons and keys
PARTICIPANT_GAZE = ("participant", "gaze")
PARTICIPANT_TIP = ("participant", "tip")
PARTICIPANT_HANDLE = ("participant", "handle")
INTENT_PICK = ("intent", "pick")
INTENT_PLACE = ("intent", "place")
LAUNCHER_EVENTS = ("launcher", "events")
SCREEN_GAZE = ("screen", "gaze")  # imported datasets: gaze on an instruction screen beside the task

STREAM_TYPES: dict[tuple[str, str], str] = {
    OPTITRACK_POSE: "RigidBodyPose",
    EYETRACKER_GAZE: "GazeRay",
    HANDLE_EVENTS: "HandleEvent",
    FUSION_GAZE: "ScreenGaze",
    FUSION_TIP: "TipPosition",
    GAME_STATE: "GameState",
    GAME_EVENTS: "GameEvent",
    GAME_POINTER: "PointerSample",
    PARTICIPANT_GAZE: "GazeSegment",
    PARTICIPANT_TIP: "TipSegment",
    PARTICIPANT_HANDLE: "HandleCommand",
    INTENT_PICK: "IntentPrediction",
    INTENT_PLACE: "IntentPrediction",
    LAUNCHER_EVENTS: "SessionEvent",
    SCREEN_GAZE: "ScreenGaze",
}

#: Every role measures its host clock against the launcher's and publishes ``<role>/clock``
#: (one entry per role, not a wildcard, so a lookup stays one dict access). Mirrors config.ROLE_NAMES.
CLOCK_STREAM = "clock"
CLOCK_ROLES = ("recorder", "game", "optitrack", "eyetracker", "handle", "fusion", "participant", "predictor")
STREAM_TYPES.update({(role, CLOCK_STREAM): "ClockOffset" for role in CLOCK_ROLES})
