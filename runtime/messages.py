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
- Every number is bounded in its type (so the JSON Schema states it): ``seq`` by MCAP's uint32,
  times and other integers by int64 (``t_ns`` from 0), coordinates by what a lab can hold
  (:data:`MAX_ABS_MM`, :data:`MAX_ABS_M`). :func:`decode` rejects a value outside them with
  :class:`OutOfRange`, and a valid sample whose vector has no direction (:meth:`Message.impossible`).
- JSON has no NaN: a value that is invalid in a sample is ``null`` on the wire (``None`` here).
- Screen coordinates are millimetres on the screen's active area: origin at its top-left corner,
  x to the right, y down (the pixel raster's directions), z towards the viewer.
"""

from __future__ import annotations

import json
import math
import re
from typing import Annotated, Any, Literal, TypeAlias, TypeVar

import msgspec

Vec2: TypeAlias = tuple[float, float]
Vec3: TypeAlias = tuple[float, float, float]
Quat: TypeAlias = tuple[float, float, float, float]

#: Largest payload any subscriber accepts; anything larger is rejected before decoding.
MAX_PAYLOAD_BYTES = 1 << 20

# --- bounds: what MCAP and the code can hold, and what a lab can measure ----------------------------

#: MCAP stores ``seq`` as a uint32 (and times as uint64); numpy and the readers hold int64.
SEQ_MAX = 2**32 - 1
INT64_MIN, INT64_MAX = -(2**63), 2**63 - 1
#: A coordinate beyond a kilometre is not a measurement of anything in a lab, but corrupt data.
MAX_ABS_MM = 1e6
MAX_ABS_M = 1e3
#: A component of a direction or a quaternion (unitless, of any length) ...
MAX_ABS_UNITLESS = 1e3
#: ... whose vector, in a valid sample, is at least this long (a shorter one has no direction).
MIN_NORM = 1e-6
#: A sample stamped more than this ahead of the receiving role's session clock is rejected
#: (:func:`ahead_of_clock`), at ``time_scale`` N more than N times this: what it allows for is
#: clocks that disagree, which they do in real time. Synchronised clocks agree to a fraction of a
#: millisecond (:mod:`runtime.clocksync`), so five seconds is a wide margin; a sample from days
#: ahead would otherwise stay the "newest" for the rest of the trial.
MAX_AHEAD_NS = 5_000_000_000

Seq: TypeAlias = Annotated[int, msgspec.Meta(ge=0, le=SEQ_MAX)]
#: Session time (from the session's start: never negative).
TimeNs: TypeAlias = Annotated[int, msgspec.Meta(ge=0, le=INT64_MAX)]
#: Any other integer: a device's clock, an offset, an exit code.
Int64: TypeAlias = Annotated[int, msgspec.Meta(ge=INT64_MIN, le=INT64_MAX)]
Count: TypeAlias = Annotated[int, msgspec.Meta(ge=0, le=INT64_MAX)]
#: A trial's index from 0; the game's idle state between trials has trial -1.
Trial: TypeAlias = Annotated[int, msgspec.Meta(ge=-1, le=INT64_MAX)]
#: Free text from a person (an annotation): a few paragraphs at most.
Text: TypeAlias = Annotated[str, msgspec.Meta(max_length=4000)]
Mm: TypeAlias = Annotated[float, msgspec.Meta(ge=-MAX_ABS_MM, le=MAX_ABS_MM)]
Metres: TypeAlias = Annotated[float, msgspec.Meta(ge=-MAX_ABS_M, le=MAX_ABS_M)]
Unitless: TypeAlias = Annotated[float, msgspec.Meta(ge=-MAX_ABS_UNITLESS, le=MAX_ABS_UNITLESS)]
Fraction: TypeAlias = Annotated[float, msgspec.Meta(ge=0.0, le=1.0)]
Vec2Mm: TypeAlias = tuple[Mm, Mm]
Vec3Mm: TypeAlias = tuple[Mm, Mm, Mm]
Vec3M: TypeAlias = tuple[Metres, Metres, Metres]
Direction: TypeAlias = tuple[Unitless, Unitless, Unitless]
Quaternion: TypeAlias = tuple[Unitless, Unitless, Unitless, Unitless]


class Message(msgspec.Struct, frozen=True, kw_only=True, forbid_unknown_fields=True):
    """Base of every wire message: a sequence number and the session time at the source."""

    t_ns: TimeNs
    seq: Seq = 0

    def impossible(self) -> str | None:
        """Why this message, though within every field's bounds, describes nothing real (None:
        it can). :func:`decode` rejects such a message as :class:`OutOfRange`."""
        return None


def _norm(v: tuple[float, ...]) -> float:
    return math.sqrt(sum(c * c for c in v))


# --- devices -----------------------------------------------------------------------------------


class RigidBodyPose(Message, frozen=True, kw_only=True):
    """One rigid body in one motion-capture frame (Motive's frame: right-handed, Y up, metres)."""

    device_t_ns: Int64
    frame_number: Int64
    body_id: Int64
    body_name: str
    position_m: Vec3M
    orientation_xyzw: Quaternion
    mean_error_m: Metres
    valid: bool
    latency_ns: Int64 | None = None
    replayed: bool = False

    def impossible(self) -> str | None:
        q = self.orientation_xyzw
        n = _norm(q)
        if self.valid and n < MIN_NORM:
            return f"orientation_xyzw {q} of a valid pose has length {n:.3g} < {MIN_NORM:g}"
        return None


class GazeRay(Message, frozen=True, kw_only=True):
    """The eye tracker's gaze ray in the tracker's own frame (mm); ``None`` fields when invalid."""

    device_t_ns: Int64
    origin_mm: Vec3Mm | None
    direction: Direction | None
    valid: bool
    pupil_mm: Mm | None = None
    replayed: bool = False

    def impossible(self) -> str | None:
        if not self.valid:
            return None
        if self.origin_mm is None or self.direction is None:
            return "a valid ray needs origin_mm and direction"
        n = _norm(self.direction)
        if n < MIN_NORM:
            return f"direction {self.direction} of a valid ray has length {n:.3g} < {MIN_NORM:g}"
        return None


HandleKind: TypeAlias = Literal["trigger_down", "trigger_up", "rotate"]


class HandleEvent(Message, frozen=True, kw_only=True):
    """A trigger pull or release, or a press of the rotate button, on the robot's handle."""

    device_t_ns: Int64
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

    x_mm: Mm | None
    y_mm: Mm | None
    valid: bool
    on_screen: bool
    eye_distance_mm: Mm | None = None
    source_seq: Seq = 0

    def impossible(self) -> str | None:
        if self.valid and (self.x_mm is None or self.y_mm is None):
            return f"a valid gaze point needs x_mm and y_mm (x_mm {self.x_mm}, y_mm {self.y_mm})"
        return None


class TipPosition(Message, frozen=True, kw_only=True):
    """The robot tip in screen mm; ``z_mm`` is its distance in front of the screen plane."""

    x_mm: Mm
    y_mm: Mm
    z_mm: Mm
    valid: bool
    source_seq: Seq = 0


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
    block_type: Count
    orientation: Count
    x_mm: Mm
    y_mm: Mm
    size_mm: Mm
    complete: bool = False
    present: bool = True


class HeldPiece(msgspec.Struct, frozen=True, kw_only=True, forbid_unknown_fields=True):
    """The piece in the gripper."""

    block_type: Count
    orientation: Count
    from_id: str


class GameState(Message, frozen=True, kw_only=True):
    """The whole visible game, published at >= 30 Hz."""

    trial: Trial
    running: bool
    objects: list[GameObject]
    held: HeldPiece | None
    gripper: GripperState
    gripper_progress: Fraction
    tip_x_mm: Mm | None
    tip_y_mm: Mm | None
    placed: Count
    to_place: Count
    highlight_id: str | None = None
    #: The time of the newest tip sample the game has taken in (None before the first): on a
    #: loaded machine it lags ``t_ns``, and a handle event waits for a tip as new as itself.
    tip_t_ns: TimeNs | None = None
    #: Held by the experimenter's pause (``running`` is false meanwhile).
    paused: bool = False


GameEventKind: TypeAlias = Literal[
    "trial_start", "pick", "place", "mismatch", "rotate", "trial_complete", "paused", "resumed"
]


class GameEvent(Message, frozen=True, kw_only=True):
    """Something that happened in the game, published as it happens.

    For ``pick``, ``place`` and ``mismatch``, ``t_ns`` is the time of the trigger pull or release
    that caused it, and ``handle_seq`` the ``seq`` of that handle event.
    """

    trial: Trial
    kind: GameEventKind
    object_id: str | None = None
    block_type: Count | None = None
    orientation: Count | None = None
    placed: Count = 0
    complete_cells: Count = 0
    handle_seq: Seq | None = None


class PointerSample(Message, frozen=True, kw_only=True):
    """The game window's pointer and what is held, for manual play (``bc/<s>/game/pointer``).

    ``x_mm``, ``y_mm``: the pointer on the screen (screen mm), ``None`` while it is outside the
    window. ``buttons``: mouse buttons held (bit 0 left, bit 1 middle, bit 2 right). ``keys``: the
    keys held, by pygame's names (``"r"``, ``"space"``), sorted. Published by the game at its frame
    rate and on every button or key change.
    """

    x_mm: Mm | None
    y_mm: Mm | None
    buttons: Count = 0
    keys: tuple[str, ...] = ()


# --- simulated participant -----------------------------------------------------------------------


class GazeSegment(Message, frozen=True, kw_only=True):
    """The simulated participant's true gaze: a saccade from ``from_mm`` at ``start_ns`` to
    ``to_mm`` at ``end_ns``, then a fixation on ``to_mm`` until the next segment starts."""

    start_ns: Int64
    end_ns: Int64
    from_mm: Vec2Mm
    to_mm: Vec2Mm
    target_id: str | None = None


class TipSegment(Message, frozen=True, kw_only=True):
    """The simulated participant's hand: the tip moves from ``from_mm`` to ``to_mm`` (screen mm,
    z in front of the screen) on a minimum-jerk path between ``start_ns`` and ``end_ns``."""

    start_ns: Int64
    end_ns: Int64
    from_mm: Vec3Mm
    to_mm: Vec3Mm
    target_id: str | None = None


class HandleCommand(Message, frozen=True, kw_only=True):
    """The simulated participant presses or releases a control at ``at_ns``."""

    at_ns: Int64
    kind: HandleKind


# --- predictor ---------------------------------------------------------------------------------


class Candidate(msgspec.Struct, frozen=True, kw_only=True, forbid_unknown_fields=True):
    id: str
    probability: Fraction


class IntentPrediction(Message, frozen=True, kw_only=True):
    """What the participant will pick next or where they will place the held piece.

    ``t_ns`` is the ``t_ns`` of the newest gaze sample used; ``state_t_ns`` the ``t_ns`` of the game
    state the prediction was made in (its candidates, the held piece): the newest the predictor had
    received at or before the gaze sample, which on a loaded machine can be older than the newest
    the game published by then. ``compute_ns`` is the wall time the prediction took, ``cpu_ns`` the
    CPU time its thread spent on it (``None`` in recordings made before it was added): where they
    differ, the predictor waited for a core.
    """

    action: Literal["pick", "place"]
    candidates: list[Candidate]
    predicted_id: str | None
    compute_ns: Count
    model: str = ""
    state_t_ns: TimeNs | None = None
    cpu_ns: Count | None = None


# --- assistance --------------------------------------------------------------------------------

AssistPolicy: TypeAlias = Literal["off", "obey", "rebel", "random"]


class AssistCommand(Message, frozen=True, kw_only=True):
    """The assistance role tells the robot where to take its tip, and why.

    ``target_id`` is the candidate the robot goes for (``None``: back to neutral, the tip where the
    hand holds it), at ``target_x_mm``/``target_y_mm`` on the screen. ``predicted_id`` and
    ``probability`` are the prediction it acted on (its most probable candidate and that one's
    probability); ``target_probability`` is the target's own. ``gaze_t_ns`` is the ``t_ns`` of the
    prediction (its newest gaze sample), so the loop's latency can be read from the recording.
    ``reason`` is a few words: ``confident``, ``cleared``, ``trial_end``.
    """

    trial: Trial
    action: Literal["pick", "place"] | None
    policy: AssistPolicy
    target_id: str | None
    target_x_mm: Mm | None = None
    target_y_mm: Mm | None = None
    predicted_id: str | None = None
    probability: Fraction | None = None
    target_probability: Fraction | None = None
    gaze_t_ns: TimeNs | None = None
    reason: str = ""

    def impossible(self) -> str | None:
        if self.target_id is not None and (self.target_x_mm is None or self.target_y_mm is None):
            return f"a command to {self.target_id!r} needs target_x_mm and target_y_mm"
        return None


class AssistResponse(Message, frozen=True, kw_only=True):
    """The simulated participant's response to the robot's tip: a ``correction`` is a movement of
    the hand against a pull that took the tip off the participant's target (``target_id``), by the
    error seen (``error_mm``), between ``start_ns`` and ``end_ns``."""

    trial: Trial
    kind: Literal["correction"]
    target_id: str
    error_mm: Mm
    start_ns: Int64
    end_ns: Int64


class RobotTip(Message, frozen=True, kw_only=True):
    """The actuated tip in the game: where the hand holds it (``hand_*``, what motion capture saw),
        the actuator's offset, and the effective tip the game picks and places with (hand + offset).

        ``goal_id`` is the candidate the actuator is going for (``None``: neutral); ``command_seq`` the
        ``seq`` of the command it follows, ``command_t_ns`` that command's ``t_ns`` and ``received_ns``
    the game's session clock when it arrived (the loop's latency is ``received_ns`` minus the
    command's ``gaze_t_ns``).
        ``yielded`` is true once the hand has left the robot's reach of the goal: it let the person
        have their way, until the next command.
    """

    hand_x_mm: Mm
    hand_y_mm: Mm
    offset_x_mm: Mm
    offset_y_mm: Mm
    x_mm: Mm
    y_mm: Mm
    goal_id: str | None = None
    command_seq: Seq | None = None
    command_t_ns: TimeNs | None = None
    received_ns: TimeNs | None = None
    yielded: bool = False


# --- session ---------------------------------------------------------------------------------

SessionEventKind: TypeAlias = Literal[
    "session_start",
    "trial_start",
    "trial_end",
    "role_died",
    "role_hung",
    "role_restarted",
    "session_end",
    # the experimenter's controls (``blockcopy control``, the live view's services): who asked is
    # in ``role`` (``experimenter`` or ``viewer``), what and why in ``detail``
    "paused",
    "resumed",
    "trial_redo",
    "aborted",
    "annotation",
    # the pace changed the time scale (``detail``: from, to and why; runtime/pace.py)
    "time_scale",
]


class SessionEvent(Message, frozen=True, kw_only=True):
    """Something the launcher did or saw, recorded with the data (``launcher/events``)."""

    kind: SessionEventKind
    role: str | None = None
    exit_code: Int64 | None = None
    restarts: Count = 0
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
    offset_ns: Int64
    previous_offset_ns: Int64
    rtt_ns: Count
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
    pid: Count
    state: Literal["starting", "ready", "running", "done", "failed"]
    counters: dict[str, Int64] = msgspec.field(default_factory=dict)
    rates_hz: dict[str, float] = msgspec.field(default_factory=dict)
    detail: str = ""
    loop_age_ms: Count = 0
    beat_lag_ms: Count = 0
    #: how far behind the session clock what the role acts on was, at most since the last heartbeat
    #: (session ms): the game's newest tip, the participant's newest picture of the game, the
    #: recorder's oldest message being written; what the launcher's pace (:mod:`runtime.pace`)
    #: slows a loaded session by
    behind_ms: Count = 0


class SessionControl(Message, frozen=True, kw_only=True):
    """The launcher's commands to every role, on ``bc/<session>/@control``.

    ``prepare_trial`` opens the recorder's file for the trial; ``start_trial`` starts it in the
    game; ``end_trial`` closes the file; ``stop`` ends every role. The experimenter's controls:
    ``pause_trial`` and ``resume_trial`` hold and continue the game (and the simulated
    participant); ``abandon_trial`` ends a trial that is to be redone: the game stops it and the
    recorder closes its file and moves it to ``abandoned/``, which readers of a study skip.
    ``time_scale``: the session clock runs at ``time_scale`` from epoch ``epoch_ns`` on (the pace
    of a loaded simulated session, :mod:`runtime.pace`): every role's bus applies it on arrival.
    """

    command: Literal[
        "prepare_trial",
        "start_trial",
        "end_trial",
        "stop",
        "pause_trial",
        "resume_trial",
        "abandon_trial",
        "time_scale",
    ]
    trial: Trial = 0
    trial_name: str = ""
    seed: Count = 0
    practice: bool = False
    #: ``time_scale``: the session clock's new rate and epoch (:meth:`SessionClock.set_rate`)
    time_scale: Annotated[float, msgspec.Meta(gt=0, le=100)] | None = None
    epoch_ns: Int64 | None = None


ExperimenterCommand: TypeAlias = Literal["pause", "resume", "redo", "abort", "annotate", "status"]


class ExperimenterRequest(Message, frozen=True, kw_only=True):
    """A request of the experimenter's to the launcher: a query on ``bc/<session>/@request``.

    ``pause`` and ``resume`` the running trial; ``redo`` it (it ends, its file is kept under
    ``abandoned/``, and it starts again from the start); ``abort`` the session (the trial's file
    is closed, every role stops); ``annotate`` with ``text``, recorded on ``launcher/events``;
    ``status``: only the reply. ``text`` is the annotation, or why (recorded with the others).
    ``client``: who asked (a terminal's user and host, a Foxglove client), as recorded.
    """

    command: ExperimenterCommand
    text: Text = ""
    client: Text = ""


class ExperimenterReply(Message, frozen=True, kw_only=True):
    """The launcher's answer to an :class:`ExperimenterRequest`: done or refused, and why;
    the trial (``-1``: none runs) and whether it is paused, after the request."""

    accepted: bool
    detail: str = ""
    trial: Int64 = -1
    paused: bool = False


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
        AssistCommand,
        AssistResponse,
        RobotTip,
        SessionEvent,
        ClockOffset,
        RoleStatus,
        SessionControl,
        ExperimenterRequest,
        ExperimenterReply,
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


class OutOfRange(MessageError):
    """A well-formed message holding a value outside its field's bounds, or an impossible one."""


#: How msgspec words a value outside a ``Meta`` bound (or beyond what a float can hold).
_BOUND_ERROR = re.compile(r"Expected `\w+` [<>]=|[Nn]umber out of range|[Ii]nteger value out of range")


def encode(message: Message) -> bytes:
    """The message's JSON bytes."""
    return _encoder.encode(message)


#: The most messages one batch payload (:func:`encode_batch`) carries.
MAX_BATCH = 256
_split = msgspec.json.Decoder(list[msgspec.Raw])


def encode_batch(encoded: list[bytes]) -> bytes:
    """One payload carrying several encoded messages of one key, in order: a JSON array of them.
    A publisher that has several samples ready at once (a device catching up, fusion working
    through a backlog) sends them as one zenoh sample: at 20x a sample each cost most of a
    loaded machine's CPU in zenoh's per-sample work, in the publisher, the router and every
    subscriber. :func:`split_batch` gives the messages back; a single message stays as it is."""
    return encoded[0] if len(encoded) == 1 else b"[" + b",".join(encoded) + b"]"


def split_batch(payload: bytes) -> list[bytes]:
    """The messages a payload carries: those of a batch (:func:`encode_batch`), in order, or the
    payload itself. A payload that is not a well-formed batch of at most :data:`MAX_BATCH` is
    given back whole, for the decoder to reject as one malformed message (as is one larger than
    :data:`MAX_PAYLOAD_BYTES` in all)."""
    if not payload.startswith(b"[") or len(payload) > MAX_PAYLOAD_BYTES:
        return [payload]
    try:
        parts = _split.decode(payload)
    except msgspec.DecodeError:
        return [payload]
    if not parts or len(parts) > MAX_BATCH:
        return [payload]
    return [bytes(part) for part in parts]


def decode(payload: bytes | bytearray | memoryview, cls: type[M]) -> M:
    """Decode and validate ``payload`` as ``cls``; raise :class:`MessageError` on any fault."""
    if len(payload) > MAX_PAYLOAD_BYTES:
        raise MessageError(f"{cls.__name__}: payload of {len(payload)} bytes exceeds {MAX_PAYLOAD_BYTES}")
    try:
        result: M = _decoders[cls].decode(payload)
    except msgspec.ValidationError as err:
        error = OutOfRange if _BOUND_ERROR.search(str(err)) else MessageError
        raise error(f"{cls.__name__}: {err}") from err
    except msgspec.DecodeError as err:
        raise MessageError(f"{cls.__name__}: not JSON ({err})") from err
    problem = result.impossible()
    if problem is not None:
        raise OutOfRange(f"{cls.__name__}: {problem}")
    return result


def ahead_of_clock(msg: Message, now_ns: int, time_scale: float = 1.0) -> str | None:
    """Why ``msg`` is stamped too far ahead of a session clock reading ``now_ns`` to be taken
    (more than :data:`MAX_AHEAD_NS`, times ``time_scale`` if above 1), or None. Every subscriber
    checks it on receipt."""
    ahead_ns, limit_ns = msg.t_ns - now_ns, MAX_AHEAD_NS * max(1.0, time_scale)
    if ahead_ns <= limit_ns:
        return None
    return (
        f"{type(msg).__name__} seq {msg.seq}: t_ns {msg.t_ns} is {ahead_ns / 1e9:.4g} s ahead of the "
        f"session clock ({now_ns}); at most {limit_ns / 1e9:g} s is allowed"
    )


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
