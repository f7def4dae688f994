"""Every data stream of a session and every role, declared once.

A :class:`Stream` is a ``(role, stream)`` key pair with the message type it carries; a
:class:`RoleSpec` is a role's name, the module that runs it and the streams it publishes. From these
two tables come the key strings (:class:`runtime.keys.SessionKeys`), the stream-to-type map the
recorder validates with (``runtime.keys.STREAM_TYPES``), the roles a config may hold
(``runtime.config.ROLE_NAMES``), the modules the launcher starts (``runtime.role.ROLE_MODULES``),
the roles that measure their clock (``runtime.keys.CLOCK_ROLES``), the access-control list of the
router (``runtime.security.PUBLISHERS``) and the batch simulator's channels. ``docs/protocol.md``
describes each stream. ``bus.publisher(stream)`` and ``bus.subscribe(stream, handler)`` take a
:class:`Stream` and are typed by it.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from runtime.messages import (
    AssistCommand,
    AssistResponse,
    ClockOffset,
    GameEvent,
    GameState,
    GazeRay,
    GazeSegment,
    HandleCommand,
    HandleEvent,
    IntentPrediction,
    Message,
    PointerSample,
    RigidBodyPose,
    RobotTip,
    ScreenGaze,
    SessionEvent,
    TipPosition,
    TipSegment,
)

M = TypeVar("M", bound=Message)


@dataclass(frozen=True)
class Stream(Generic[M]):
    """One data stream: published on ``bc/<session>/<role>/<name>``, carrying ``type``.

    ``only``: when only some sessions have it (``manual play``, ``imported datasets``); the batch
    simulator publishes none of those. Iterating gives ``(role, name)``, as key builders take it.
    """

    role: str
    name: str
    type: type[M]
    only: str | None = None

    @property
    def pair(self) -> tuple[str, str]:
        return (self.role, self.name)

    @property
    def suffix(self) -> str:
        """``/<role>/<name>``: how a recorded channel's topic ends, whatever the session."""
        return f"/{self.role}/{self.name}"

    @property
    def type_name(self) -> str:
        return self.type.__name__

    def __iter__(self) -> Iterator[str]:
        return iter(self.pair)

    def __str__(self) -> str:
        return f"{self.role}/{self.name}"


OPTITRACK_POSE = Stream("optitrack", "pose", RigidBodyPose)
EYETRACKER_GAZE = Stream("eyetracker", "gaze", GazeRay)
HANDLE_EVENTS = Stream("handle", "events", HandleEvent)
FUSION_GAZE = Stream("fusion", "gaze", ScreenGaze)
FUSION_TIP = Stream("fusion", "tip", TipPosition)
GAME_STATE = Stream("game", "state", GameState)
GAME_EVENTS = Stream("game", "events", GameEvent)
#: manual play: the game window's pointer, buttons and keys
GAME_POINTER = Stream("game", "pointer", PointerSample, only="manual play")
PARTICIPANT_GAZE = Stream("participant", "gaze", GazeSegment)
PARTICIPANT_TIP = Stream("participant", "tip", TipSegment)
PARTICIPANT_HANDLE = Stream("participant", "handle", HandleCommand)
#: assisted sessions: how the simulated participant responded to the robot (corrections)
PARTICIPANT_RESPONSE = Stream("participant", "response", AssistResponse, only="assisted sessions")
INTENT_PICK = Stream("intent", "pick", IntentPrediction)
INTENT_PLACE = Stream("intent", "place", IntentPrediction)
#: assisted sessions: the robot's actuated tip, as the game moves it (hand, offset, effective tip)
GAME_ROBOT = Stream("game", "robot", RobotTip, only="assisted sessions")
ASSIST_COMMAND = Stream("assist", "command", AssistCommand)
LAUNCHER_EVENTS = Stream("launcher", "events", SessionEvent)
#: imported datasets: gaze on an instruction screen beside the task
SCREEN_GAZE = Stream("screen", "gaze", ScreenGaze, only="imported datasets")

#: Every role measures its host clock against the launcher's and publishes ``<role>/clock``.
CLOCK_STREAM = "clock"


def clock_stream(role: str) -> Stream[ClockOffset]:
    """``<role>/clock``: the role's clock measurements."""
    return Stream(role, CLOCK_STREAM, ClockOffset)


@dataclass(frozen=True)
class RoleSpec:
    """A role: its name (as in the config and the keys), the module with its ``main(ctx)``, and the
    streams it publishes (besides its own ``<name>/clock``)."""

    name: str
    module: str
    publishes: tuple[Stream[Any], ...] = ()

    @property
    def key_chunks(self) -> tuple[str, ...]:
        """The role chunks of the data keys it may publish under: its own and its streams'."""
        return tuple(dict.fromkeys((self.name, *(s.role for s in self.publishes))))


#: The roles a session config can hold, in the order the launcher starts them.
ROLES: tuple[RoleSpec, ...] = (
    RoleSpec("recorder", "recorder.role"),
    RoleSpec("game", "game.role", (GAME_EVENTS, GAME_STATE, GAME_POINTER, GAME_ROBOT)),
    RoleSpec("optitrack", "devices.optitrack", (OPTITRACK_POSE,)),
    RoleSpec("eyetracker", "devices.eyetracker", (EYETRACKER_GAZE,)),
    RoleSpec("handle", "devices.handle", (HANDLE_EVENTS,)),
    RoleSpec("fusion", "devices.fusion", (FUSION_GAZE, FUSION_TIP)),
    RoleSpec(
        "participant",
        "devices.participant.role",
        (PARTICIPANT_GAZE, PARTICIPANT_HANDLE, PARTICIPANT_TIP, PARTICIPANT_RESPONSE),
    ),
    RoleSpec("predictor", "predictor.role", (INTENT_PICK, INTENT_PLACE)),
    RoleSpec("assist", "assist.role", (ASSIST_COMMAND,)),
    RoleSpec("viewer", "viewer.role"),
)
#: The session's zenoh router: started first, by the launcher, never named in a config.
ROUTER = RoleSpec("router", "runtime.router")
#: The launcher opens a bus too (it publishes its events and the trials' commands).
LAUNCHER = RoleSpec("launcher", "runtime.launcher", (LAUNCHER_EVENTS,))

#: Every stream of the protocol (the roles' and the imported datasets').
STREAMS: tuple[Stream[Any], ...] = (
    *(s for r in (*ROLES, LAUNCHER) for s in r.publishes),
    SCREEN_GAZE,
)
