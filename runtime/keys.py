"""Every zenoh key expression of a session, built here and nowhere else.

Data:    ``bc/<session>/<role>/<stream>``. Control: ``bc/<session>/@<what>/...``. Because ``@`` chunks
are verbatim in zenoh, ``bc/<session>/**`` matches data keys only and never control traffic.
"""

from __future__ import annotations

from dataclasses import dataclass

from runtime.streams import (
    ASSIST_COMMAND,
    CLOCK_STREAM,
    EYETRACKER_GAZE,
    FUSION_GAZE,
    FUSION_TIP,
    GAME_EVENTS,
    GAME_POINTER,
    GAME_ROBOT,
    GAME_STATE,
    HANDLE_EVENTS,
    INTENT_PICK,
    INTENT_PLACE,
    LAUNCHER_EVENTS,
    OPTITRACK_POSE,
    PARTICIPANT_GAZE,
    PARTICIPANT_HANDLE,
    PARTICIPANT_RESPONSE,
    PARTICIPANT_TIP,
    ROLES,
    SCREEN_GAZE,
    STREAMS,
    Stream,
)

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
    def request(self) -> str:
        """The launcher's queryable for the experimenter's requests (pause, redo, annotate ...)."""
        return f"{self.prefix}/@request"

    def scene(self, topic: str) -> str:
        """The recorder's live copy of a scene channel (``/scene/update`` → ``@scene/update``),
        for the live view: the scene messages it writes, as it writes them."""
        return f"{self.prefix}/@scene/{_check_chunk(topic.removeprefix('/scene/'), 'scene topic')}"

    @property
    def all_scene(self) -> str:
        return f"{self.prefix}/@scene/*"

    @staticmethod
    def scene_topic(key: str) -> str:
        """The scene channel of a :meth:`scene` key (``.../@scene/update`` → ``/scene/update``)."""
        return "/scene/" + key.rsplit("/", 1)[1]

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


# The streams and roles are declared in runtime/streams.py; these are derived from them.
STREAM_TYPES: dict[tuple[str, str], str] = {s.pair: s.type_name for s in STREAMS}
#: Every role measures its host clock against the launcher's and publishes ``<role>/clock`` (one
#: entry per role, not a wildcard, so a lookup stays one dict access).
CLOCK_ROLES = tuple(r.name for r in ROLES)
STREAM_TYPES.update({(role, CLOCK_STREAM): "ClockOffset" for role in CLOCK_ROLES})

__all__ = [
    "ASSIST_COMMAND",
    "CLOCK_ROLES",
    "CLOCK_STREAM",
    "EYETRACKER_GAZE",
    "FUSION_GAZE",
    "FUSION_TIP",
    "GAME_EVENTS",
    "GAME_POINTER",
    "GAME_ROBOT",
    "GAME_STATE",
    "HANDLE_EVENTS",
    "INTENT_PICK",
    "INTENT_PLACE",
    "LAUNCHER_EVENTS",
    "OPTITRACK_POSE",
    "PARTICIPANT_GAZE",
    "PARTICIPANT_HANDLE",
    "PARTICIPANT_RESPONSE",
    "PARTICIPANT_TIP",
    "ROOT",
    "SCREEN_GAZE",
    "STREAM_TYPES",
    "SessionKeys",
    "Stream",
]
