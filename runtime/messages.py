"""Every wire message of a study session, defined once.

Each message is a frozen :class:`msgspec.Struct`. Its JSON encoding (what travels on zenoh and is
stored in MCAP) and its JSON Schema (stored beside it in MCAP) are both derived from the one class
definition, so the three can never disagree. msgspec was chosen over pydantic or dataclasses +
jsonschema because it does encoding, validating decoding and schema generation from one typed
definition and decodes about ten times faster than the alternatives, which matters on a 75 Hz path.

Conventions (see ``docs/protocol.md``):
- ``seq``: per publisher, from 0, no gaps. ``t_ns``: the session clock when the sample was taken at
  its source. Device samples also carry ``device_t_ns``: the device's own clock, in nanoseconds.
- Units live in field names: ``_m`` metres, ``_mm`` millimetres, ``_ns`` nanoseconds.
- JSON has no NaN: a value that is invalid in a sample is ``null`` on the wire (``None`` here).
- Screen coordinates are millimetres on the screen's active area: origin at its top-left corner,
  x to the right, y down (the pixel raster's directions), z towards the viewer.
"""

from __future__ import annotations

import json
from typing import Any, Literal, TypeAlias, TypeVar

import msgspec

Vec2: TypeAlias = tuple[float, float]
Vec3: TypeAlias = tuple[float, float, float]
Quat: TypeAlias = tuple[float, float, float, float]

#: Largest payload any subscriber accepts; anything larger is rejected before decoding.
MAX_PAYLOAD_BYTES = 1 << 20


class Message(msgspec.Struct, frozen=True, kw_only=True, forbid_unknown_fields=True):
    """Base of every wire message: a sequence number and the session time at the source."""

    t_ns: int
    seq: int = 0


# --- devices -----------------------------------------------------------------------------------


class RigidBodyPose(Message, frozen=True, kw_only=True):
    """One rigid body in one motion-capture frame (Motive's frame: right-handed, Y up, metres)."""

    device_t_ns: int
    frame_number: int
    body_id: int
    body_name: str
    position_m: Vec3
    orientation_xyzw: Quat
    mean_error_m: float
    valid: bool
    latency_ns: int | None = None
    replayed: bool = False


class GazeRay(Message, frozen=True, kw_only=True):
    """The eye tracker's gaze ray in the tracker's own frame (mm); ``None`` fields when invalid."""

    device_t_ns: int
    origin_mm: Vec3 | None
    direction: Vec3 | None
    valid: bool
    pupil_mm: float | None = None
    replayed: bool = False


HandleKind: TypeAlias = Literal["trigger_down", "trigger_up", "rotate"]


class HandleEvent(Message, frozen=True, kw_only=True):
    """A trigger pull or release, or a press of the rotate button, on the robot's handle."""

    device_t_ns: int
    kind: HandleKind
    replayed: bool = False


# --- fusion ------------------------------------------------------------------------------------


class ScreenGaze(Message, frozen=True, kw_only=True):
    """The gaze ray intersected with the screen plane, in screen mm.

    ``t_ns`` is copied from the gaze sample it was computed from. ``on_screen`` is false when the
    point lies outside the active area (the point is still given); ``valid`` is false when there is
    no intersection at all (invalid ray, ray parallel to or pointing away from the screen, or no
    robot pose).
    """

    x_mm: float | None
    y_mm: float | None
    valid: bool
    on_screen: bool
    eye_distance_mm: float | None = None
    source_seq: int = 0


class TipPosition(Message, frozen=True, kw_only=True):
    """The robot tip in screen mm; ``z_mm`` is its distance in front of the screen plane."""

    x_mm: float
    y_mm: float
    z_mm: float
    valid: bool
    source_seq: int = 0


# --- game --------------------------------------------------------------------------------------

ObjectKind: TypeAlias = Literal["stock", "cell"]
GripperState: TypeAlias = Literal["open", "closing", "closed", "opening"]


class GameObject(msgspec.Struct, frozen=True, kw_only=True, forbid_unknown_fields=True):
    """A stock piece or a pattern cell as drawn on the screen.

    ``block_type`` is 0..3 in the block-copy game (other sources may use more types: imported GAIPAT
    recordings use 0..7); ``orientation`` counts quarter turns clockwise, 0..3. A stock slot that
    is empty has ``present`` false. ``stock`` objects are what can be picked, ``cell`` objects where
    pieces go.
    """

    id: str
    kind: ObjectKind
    block_type: int
    orientation: int
    x_mm: float
    y_mm: float
    size_mm: float
    complete: bool = False
    present: bool = True


class HeldPiece(msgspec.Struct, frozen=True, kw_only=True, forbid_unknown_fields=True):
    """The piece in the gripper."""

    block_type: int
    orientation: int
    from_id: str


class GameState(Message, frozen=True, kw_only=True):
    """The whole visible game, published at >= 30 Hz."""

    trial: int
    running: bool
    objects: list[GameObject]
    held: HeldPiece | None
    gripper: GripperState
    gripper_progress: float
    tip_x_mm: float | None
    tip_y_mm: float | None
    placed: int
    to_place: int
    highlight_id: str | None = None


GameEventKind: TypeAlias = Literal["trial_start", "pick", "place", "mismatch", "rotate", "trial_complete"]


class GameEvent(Message, frozen=True, kw_only=True):
    """Something that happened in the game, published as it happens.

    For ``pick``, ``place`` and ``mismatch``, ``t_ns`` is the time of the trigger pull or release
    that caused it, and ``handle_seq`` the ``seq`` of that handle event.
    """

    trial: int
    kind: GameEventKind
    object_id: str | None = None
    block_type: int | None = None
    orientation: int | None = None
    placed: int = 0
    complete_cells: int = 0
    handle_seq: int | None = None


class PointerSample(Message, frozen=True, kw_only=True):
    """The game window's pointer and what is held, for manual play (``bc/<s>/game/pointer``).

    ``x_mm``, ``y_mm``: the pointer on the screen (screen mm), ``None`` while it is outside the
    window. ``buttons``: mouse buttons held (bit 0 left, bit 1 middle, bit 2 right). ``keys``: the
    keys held, by pygame's names (``"r"``, ``"space"``), sorted. Published by the game at its frame
    rate and on every button or key change.
    """

    x_mm: float | None
    y_mm: float | None
    buttons: int = 0
    keys: tuple[str, ...] = ()


# --- simulated participant -----------------------------------------------------------------------


class GazeSegment(Message, frozen=True, kw_only=True):
    """The simulated participant's true gaze: a saccade from ``from_mm`` at ``start_ns`` to
    ``to_mm`` at ``end_ns``, then a fixation on ``to_mm`` until the next segment starts."""

    start_ns: int
    end_ns: int
    from_mm: Vec2
    to_mm: Vec2
    target_id: str | None = None


class TipSegment(Message, frozen=True, kw_only=True):
    """The simulated participant's hand: the tip moves from ``from_mm`` to ``to_mm`` (screen mm,
    z in front of the screen) on a minimum-jerk path between ``start_ns`` and ``end_ns``."""

    start_ns: int
    end_ns: int
    from_mm: Vec3
    to_mm: Vec3
    target_id: str | None = None


class HandleCommand(Message, frozen=True, kw_only=True):
    """The simulated participant presses or releases a control at ``at_ns``."""

    at_ns: int
    kind: HandleKind


# --- predictor ---------------------------------------------------------------------------------


class Candidate(msgspec.Struct, frozen=True, kw_only=True, forbid_unknown_fields=True):
    id: str
    probability: float


class IntentPrediction(Message, frozen=True, kw_only=True):
    """What the participant will pick next or where they will place the held piece.

    ``t_ns`` is the ``t_ns`` of the newest gaze sample used.
    """

    action: Literal["pick", "place"]
    candidates: list[Candidate]
    predicted_id: str | None
    compute_ns: int
    model: str = ""


# --- session ---------------------------------------------------------------------------------

SessionEventKind: TypeAlias = Literal[
    "session_start", "trial_start", "trial_end", "role_died", "role_hung", "role_restarted", "session_end"
]


class SessionEvent(Message, frozen=True, kw_only=True):
    """Something the launcher did or saw, recorded with the data (``launcher/events``)."""

    kind: SessionEventKind
    role: str | None = None
    exit_code: int | None = None
    restarts: int = 0
    detail: str = ""


class ClockOffset(Message, frozen=True, kw_only=True):
    """One measurement of a role's host clock against the launcher's (``<role>/clock``).

    ``offset_ns`` = launcher host time − this host's time (NTP style, the fastest of a burst of
    queries), ``rtt_ns`` that query's round trip. From this message on, the role's ``t_ns`` include
    ``offset_ns``; before it, ``previous_offset_ns``. ``keys``: the data keys the role publishes, so
    a reader knows which to correct.
    """

    role: str
    host: str
    offset_ns: int
    previous_offset_ns: int
    rtt_ns: int
    keys: list[str] = msgspec.field(default_factory=list)


# --- control -----------------------------------------------------------------------------------


class RoleStatus(Message, frozen=True, kw_only=True):
    """A role's heartbeat and counters, on ``bc/<session>/@status/<role>``.

    ``loop_age_ms``: how long ago the role's main loop last checked in; a large value with a
    running heartbeat means the main loop hangs. ``beat_lag_ms``: the most the heartbeat thread
    woke up late over the last few seconds, which is how starved of CPU the process is: the
    launcher allows a main loop that much more (and more) before it calls it hung.
    """

    role: str
    pid: int
    state: Literal["starting", "ready", "running", "done", "failed"]
    counters: dict[str, int] = msgspec.field(default_factory=dict)
    rates_hz: dict[str, float] = msgspec.field(default_factory=dict)
    detail: str = ""
    loop_age_ms: int = 0
    beat_lag_ms: int = 0


class SessionControl(Message, frozen=True, kw_only=True):
    """The launcher's commands to every role, on ``bc/<session>/@control``.

    ``prepare_trial`` opens the recorder's file for the trial; ``start_trial`` starts it in the
    game; ``end_trial`` closes the file; ``stop`` ends every role.
    """

    command: Literal["prepare_trial", "start_trial", "end_trial", "stop"]
    trial: int = 0
    trial_name: str = ""
    seed: int = 0
    practice: bool = False


#: Every message type, by its schema name (the MCAP schema name is ``blockcopy.<Name>``).
MESSAGE_TYPES: dict[str, type[Message]] = {
    cls.__name__: cls
    for cls in (
        RigidBodyPose,
        GazeRay,
        HandleEvent,
        ScreenGaze,
        TipPosition,
        GameState,
        GameEvent,
        PointerSample,
        GazeSegment,
        TipSegment,
        HandleCommand,
        IntentPrediction,
        SessionEvent,
        ClockOffset,
        RoleStatus,
        SessionControl,
    )
}

SCHEMA_PREFIX = "blockcopy."

M = TypeVar("M", bound=Message)

_encoder = msgspec.json.Encoder()
_decoders: dict[type[Message], msgspec.json.Decoder[Any]] = {
    cls: msgspec.json.Decoder(cls) for cls in MESSAGE_TYPES.values()
}


class MessageError(ValueError):
    """A payload that is not a valid message of the expected type."""


def encode(message: Message) -> bytes:
    """The message's JSON bytes."""
    return _encoder.encode(message)


def decode(payload: bytes | bytearray | memoryview, cls: type[M]) -> M:
    """Decode and validate ``payload`` as ``cls``; raise :class:`MessageError` on any fault."""
    if len(payload) > MAX_PAYLOAD_BYTES:
        raise MessageError(f"{cls.__name__}: payload of {len(payload)} bytes exceeds {MAX_PAYLOAD_BYTES}")
    try:
        result: M = _decoders[cls].decode(payload)
    except msgspec.ValidationError as err:
        raise MessageError(f"{cls.__name__}: {err}") from err
    except msgspec.DecodeError as err:
        raise MessageError(f"{cls.__name__}: not JSON ({err})") from err
    return result


def schema_name(cls: type[Message]) -> str:
    return SCHEMA_PREFIX + cls.__name__


def json_schema(cls: type[Message]) -> dict[str, Any]:
    """A self-contained JSON Schema (draft 2020-12) for ``cls``."""
    schema, components = msgspec.json.schema_components([cls], ref_template="#/$defs/{name}")
    body = dict(components[cls.__name__])
    defs = {name: s for name, s in components.items() if name != cls.__name__}
    result: dict[str, Any] = {"$schema": "https://json-schema.org/draft/2020-12/schema", **body}
    result["title"] = schema_name(cls)
    if defs:
        result["$defs"] = defs
    del schema
    return result


def json_schema_bytes(cls: type[Message]) -> bytes:
    return json.dumps(json_schema(cls), sort_keys=True).encode()
