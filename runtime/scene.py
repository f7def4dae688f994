"""The session drawn for Foxglove: scene channels in Foxglove's well-known JSON schemas.

Foxglove's panels draw a channel when its schema is one they know, matched by its exact name
(``foxglove.SceneUpdate``, ``foxglove.FrameTransforms``) and its messages in that shape (times as
``{sec, nsec}``). :class:`SceneBuilder` watches the messages a recording takes in and, at
:data:`SCENE_PERIOD_NS` of session time (what a viewer needs, not every sample), makes:

- ``/scene/update`` (``foxglove.SceneUpdate``, frame ``screen``): the screen, every stock piece
  and pattern cell (coloured by block type; a cell still to fill is faint, a completed one solid,
  an empty stock slot is left out), the held piece at the tip, the tip the game uses, the hand's
  tip (with an actuated robot), the gaze point, and the predicted candidate with its probability;
- ``/scene/transforms`` (``foxglove.FrameTransforms``): ``world`` (motion capture) → ``screen``
  (from the config's screen pose), ``world`` → ``robot`` (the newest pose) and ``robot`` →
  ``tip`` (the config's tip offset), so the 3D panel shows where the person holds the robot;
- ``/scene/intent`` (``blockcopy.scene.Intent``, a plot panel's): the action about to be taken,
  the predicted candidate, its probability, the gaze's distance to it, and every candidate's
  probability by a plot-path-safe name (``pick.stock_1``, ``place.cell_7``);
- ``/scene/events`` (``blockcopy.scene.Event``, a state transitions panel's), as they happen: the
  game's events and the launcher's (trial start and end, pause, redo, annotations, failures).

Their topics are the same in every session (the data topics carry the session id), so one
layout (``docs/foxglove/blockcopy-layout.json``) opens every recording and every live view.

The ``screen`` frame is the screen's: x right and y down along it in metres, z towards the
viewer (the tip is drawn ``z_mm`` in front). The schemas are the official ones of the
``@foxglove/schemas`` package (MIT), vendored in ``runtime/foxglove_schemas/``; the node checker
validates every message against the package itself.
"""

from __future__ import annotations

import json
import struct
from functools import cache
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from runtime.geometry import matrix_to_quat
from runtime.messages import (
    GameEvent,
    GameObject,
    GameState,
    IntentPrediction,
    Message,
    RigidBodyPose,
    RobotTip,
    ScreenGaze,
    SessionEvent,
)

#: Session time between two scene messages: 10 Hz.
SCENE_PERIOD_NS = 100_000_000
#: How long an entity stays drawn after its update: a piece taken from its slot, a gaze lost, vanish.
SCENE_LIFETIME_NS = 250_000_000
SCENE_UPDATE_TOPIC = "/scene/update"
SCENE_TRANSFORMS_TOPIC = "/scene/transforms"
SCENE_INTENT_TOPIC = "/scene/intent"
SCENE_EVENTS_TOPIC = "/scene/events"
SCENE_SCHEMAS = {
    SCENE_UPDATE_TOPIC: "foxglove.SceneUpdate",
    SCENE_TRANSFORMS_TOPIC: "foxglove.FrameTransforms",
    SCENE_INTENT_TOPIC: "blockcopy.scene.Intent",
    SCENE_EVENTS_TOPIC: "blockcopy.scene.Event",
}
#: The attachment of a live scene sample (``bc/<session>/@scene/<name>``, the recorder's copy for
#: the live view): its log time in session ns, as written to the recording.
LIVE_LOG_TIME = struct.Struct("<q")
SCHEMA_DIR = Path(__file__).resolve().parent / "foxglove_schemas"
#: The four block types' colours (RGBA 0..1), as the game draws their dark half.
BLOCK_COLOURS = ((0.15, 0.15, 0.15), (0.35, 0.35, 0.75), (0.75, 0.35, 0.35), (0.35, 0.65, 0.35))
MM = 1e-3


_TIME_SCHEMA = {
    "type": "object",
    "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}},
    "required": ["sec", "nsec"],
}
_PROBABILITIES = {"type": "object", "additionalProperties": {"type": "number", "minimum": 0, "maximum": 1}}
#: The schemas of our own plot and event channels (Foxglove reads them by their fields).
OWN_SCHEMAS: dict[str, dict[str, Any]] = {
    "blockcopy.scene.Intent": {
        "title": "blockcopy.scene.Intent",
        "description": "The prediction for the action about to be taken, for a plot panel (10 Hz)",
        "type": "object",
        "properties": {
            "timestamp": _TIME_SCHEMA,
            "action": {"enum": ["pick", "place"]},
            "predicted": {
                "anyOf": [{"type": "string"}, {"type": "null"}],
                "description": "the predicted candidate's id",
            },
            "probability": {"type": "number", "minimum": 0, "maximum": 1},
            "gaze_distance_mm": {
                "anyOf": [{"type": "number"}, {"type": "null"}],
                "description": "the gaze point's distance to the predicted candidate (null: no gaze)",
            },
            "pick": _PROBABILITIES,
            "place": _PROBABILITIES,
        },
        "required": ["timestamp", "action", "predicted", "probability", "gaze_distance_mm", "pick", "place"],
    },
    "blockcopy.scene.Event": {
        "title": "blockcopy.scene.Event",
        "description": "A game or launcher event, for a state transitions panel",
        "type": "object",
        "properties": {
            "timestamp": _TIME_SCHEMA,
            "source": {"enum": ["game", "launcher"]},
            "kind": {"type": "string"},
            "trial": {"type": "integer"},
            "detail": {"type": "string"},
        },
        "required": ["timestamp", "source", "kind", "trial", "detail"],
    },
}


@cache
def schema_bytes(name: str) -> bytes:
    """The JSON schema of a scene channel: Foxglove's official one for a well-known type
    (``foxglove.SceneUpdate``), else ours (:data:`OWN_SCHEMAS`)."""
    if name in OWN_SCHEMAS:
        return json.dumps(OWN_SCHEMAS[name], separators=(",", ":")).encode()
    return (SCHEMA_DIR / f"{name.removeprefix('foxglove.')}.json").read_bytes()


def plot_name(object_id: str) -> str:
    """An object id as a field name a plot path can hold: ``stock/1`` → ``stock_1``."""
    return object_id.replace("/", "_")


def stamp(t_ns: int) -> dict[str, int]:
    t = max(0, t_ns)
    return {"sec": t // 1_000_000_000, "nsec": t % 1_000_000_000}


def _vec(x: float, y: float, z: float) -> dict[str, float]:
    return {"x": float(x), "y": float(y), "z": float(z)}


def _pose(x_mm: float, y_mm: float, z_mm: float = 0.0) -> dict[str, Any]:
    return {
        "position": _vec(x_mm * MM, y_mm * MM, z_mm * MM),
        "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
    }


def _colour(rgb: tuple[float, float, float], a: float = 1.0) -> dict[str, float]:
    return {"r": rgb[0], "g": rgb[1], "b": rgb[2], "a": a}


def _entity(t_ns: int, id_: str, **parts: list[dict[str, Any]]) -> dict[str, Any]:
    entity: dict[str, Any] = {
        "timestamp": stamp(t_ns),
        "frame_id": "screen",
        "id": id_,
        "lifetime": {"sec": 0, "nsec": SCENE_LIFETIME_NS},
        "frame_locked": True,
        "metadata": [],
    }
    for kind in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"):
        entity[kind] = parts.get(kind, [])
    return entity


def _cube(
    x_mm: float, y_mm: float, size_mm: tuple[float, float, float], rgba: dict[str, float], z_mm: float = 0.0
):
    return {"pose": _pose(x_mm, y_mm, z_mm), "size": _vec(*(s * MM for s in size_mm)), "color": rgba}


def _sphere(x_mm: float, y_mm: float, z_mm: float, d_mm: float, rgba: dict[str, float]) -> dict[str, Any]:
    return {"pose": _pose(x_mm, y_mm, z_mm), "size": _vec(d_mm * MM, d_mm * MM, d_mm * MM), "color": rgba}


def _text(x_mm: float, y_mm: float, z_mm: float, text: str) -> dict[str, Any]:
    return {
        "pose": _pose(x_mm, y_mm, z_mm),
        "billboard": True,
        "font_size": 14.0,
        "scale_invariant": True,
        "color": _colour((1.0, 1.0, 1.0)),
        "text": text,
    }


def _transform(t_ns: int, parent: str, child: str, xyz: Any, quat: Any) -> dict[str, Any]:
    return {
        "timestamp": stamp(t_ns),
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": _vec(*xyz),
        "rotation": {"x": float(quat[0]), "y": float(quat[1]), "z": float(quat[2]), "w": float(quat[3])},
    }


class SceneBuilder:
    """Watches a recording's messages; every :data:`SCENE_PERIOD_NS` of game time, the scene."""

    def __init__(
        self,
        screen_mm: tuple[float, float],
        screen_origin_m: tuple[float, float, float],
        screen_axes: tuple[Any, Any, Any],
        tip_m: tuple[float, float, float],
    ) -> None:
        self.width_mm, self.height_mm = screen_mm
        self.screen_origin_m = screen_origin_m
        self.screen_quat = matrix_to_quat(np.column_stack(screen_axes))
        self.tip_m = tip_m
        self._next_ns: int | None = None
        self._gaze: ScreenGaze | None = None
        self._pose: RigidBodyPose | None = None
        self._robot: RobotTip | None = None
        self._intent: dict[str, IntentPrediction] = {}
        self._looks: dict[GameObject, dict[str, Any]] = {}

    @classmethod
    def for_config(cls, config: Any) -> SceneBuilder:
        """From a :class:`runtime.config.SessionConfig` (its screen and robot sections)."""
        from runtime.config import screen_geometry

        screen = screen_geometry(config)
        axes = (screen.x_axis, screen.y_axis, screen.normal)
        origin = tuple(float(v) for v in screen.origin_m)
        return cls((screen.width_mm, screen.height_mm), origin, axes, tuple(config.robot.tip_m))  # type: ignore[arg-type]

    def observe(self, msg: Message) -> list[tuple[str, dict[str, Any]]]:
        """Take in one message; the scene messages due now (``(topic, message)``), if any."""
        if isinstance(msg, ScreenGaze):
            self._gaze = msg if msg.valid else None  # a lost gaze is not drawn where it last was
        elif isinstance(msg, RigidBodyPose) and msg.valid:
            self._pose = msg
        elif isinstance(msg, RobotTip):
            self._robot = msg
        elif isinstance(msg, IntentPrediction):
            self._intent[msg.action] = msg
        elif isinstance(msg, GameEvent):
            return [
                (SCENE_EVENTS_TOPIC, self.event(msg.t_ns, "game", msg.kind, msg.trial, msg.object_id or ""))
            ]
        elif isinstance(msg, SessionEvent):
            detail = " ".join(x for x in (msg.role or "", msg.detail) if x)
            return [(SCENE_EVENTS_TOPIC, self.event(msg.t_ns, "launcher", msg.kind, -1, detail))]
        elif isinstance(msg, GameState) and self.due(msg.t_ns):
            # a state past the next due time, or from before the last one (a new trial's clock)
            self._next_ns = msg.t_ns - msg.t_ns % SCENE_PERIOD_NS + SCENE_PERIOD_NS
            return [
                (SCENE_UPDATE_TOPIC, self.update(msg)),
                (SCENE_TRANSFORMS_TOPIC, self.transforms(msg.t_ns)),
                (SCENE_INTENT_TOPIC, self.intent(msg)),
            ]
        return []

    def due(self, state_t_ns: int) -> bool:
        """Whether a game state at ``state_t_ns`` makes the next scene: it is past the next due
        time, or from before the last one (a new trial's clock)."""
        n = self._next_ns
        return n is None or state_t_ns >= n or state_t_ns < n - SCENE_PERIOD_NS

    @staticmethod
    def event(t_ns: int, source: str, kind: str, trial: int, detail: str) -> dict[str, Any]:
        return {"timestamp": stamp(t_ns), "source": source, "kind": kind, "trial": trial, "detail": detail}

    def intent(self, state: GameState) -> dict[str, Any]:
        """The prediction for the action about to be taken in ``state``, for a plot."""
        action = "pick" if state.held is None else "place"
        current = self._intent.get(action)
        predicted = current.predicted_id if current is not None else None
        p = 0.0
        distance = None
        if current is not None and predicted is not None:
            p = next((c.probability for c in current.candidates if c.id == predicted), 0.0)
            o = next((o for o in state.objects if o.id == predicted), None)
            gaze = self._gaze
            if o is not None and gaze is not None and gaze.x_mm is not None and gaze.y_mm is not None:
                distance = round(float(np.hypot(gaze.x_mm - o.x_mm, gaze.y_mm - o.y_mm)), 2)
        out: dict[str, Any] = {
            "timestamp": stamp(state.t_ns),
            "action": action,
            "predicted": predicted,
            "probability": float(p),
            "gaze_distance_mm": distance,
        }
        for a in ("pick", "place"):
            pred = self._intent.get(a)
            out[a] = {} if pred is None else {plot_name(c.id): float(c.probability) for c in pred.candidates}
        return out

    def transforms(self, t_ns: int) -> dict[str, Any]:
        out = [_transform(t_ns, "world", "screen", self.screen_origin_m, self.screen_quat)]
        pose = self._pose
        if pose is not None:
            out.append(_transform(t_ns, "world", "robot", pose.position_m, pose.orientation_xyzw))
            out.append(_transform(t_ns, "robot", "tip", self.tip_m, (0.0, 0.0, 0.0, 1.0)))
        return {"transforms": out}

    def _object(self, t_ns: int, o: GameObject) -> dict[str, Any]:
        """A piece's or cell's entity: made once per look of the object (most do not change
        between two updates), stamped anew each time."""
        look = self._looks.get(o)
        if look is None:
            if len(self._looks) > 4096:  # a long session's many looks: start again
                self._looks.clear()
            look = self._looks[o] = self._make_object(o)
        return {**look, "timestamp": stamp(t_ns)}

    def _make_object(self, o: GameObject) -> dict[str, Any]:
        rgb = BLOCK_COLOURS[o.block_type % len(BLOCK_COLOURS)]
        if o.kind == "cell":
            alpha = 1.0 if o.complete else 0.25
            cube = _cube(o.x_mm, o.y_mm, (o.size_mm, o.size_mm, 2.0), _colour(rgb, alpha), z_mm=1.0)
        else:
            cube = _cube(o.x_mm, o.y_mm, (o.size_mm, o.size_mm, 6.0), _colour(rgb), z_mm=3.0)
        turn = f"{o.orientation * 90}°"
        return _entity(0, o.id, cubes=[cube], texts=[_text(o.x_mm, o.y_mm, 8.0, f"{o.id} {turn}")])

    def update(self, state: GameState) -> dict[str, Any]:
        t = state.t_ns
        w, h = self.width_mm, self.height_mm
        entities = [
            _entity(t, "screen", cubes=[_cube(w / 2, h / 2, (w, h, 2.0), _colour((0.5, 0.5, 0.5)), -1.0)])
        ]
        entities += [self._object(t, o) for o in state.objects if o.kind == "cell" or o.present]
        if state.tip_x_mm is not None and state.tip_y_mm is not None:
            x, y = state.tip_x_mm, state.tip_y_mm
            parts = [_sphere(x, y, 10.0, 14.0, _colour((0.2, 0.5, 1.0)))]
            cubes = []
            if state.held is not None:
                rgb = BLOCK_COLOURS[state.held.block_type % len(BLOCK_COLOURS)]
                cubes.append(_cube(x, y, (40.0, 40.0, 6.0), _colour(rgb, 0.9), z_mm=6.0))
            entities.append(_entity(t, "tip", spheres=parts, cubes=cubes))
        robot = self._robot
        if robot is not None:
            hand = _sphere(robot.hand_x_mm, robot.hand_y_mm, 10.0, 10.0, _colour((1.0, 0.6, 0.1)))
            entities.append(_entity(t, "hand", spheres=[hand]))
        gaze = self._gaze
        if gaze is not None and gaze.x_mm is not None and gaze.y_mm is not None:
            entities.append(
                _entity(
                    t,
                    "gaze",
                    spheres=[_sphere(gaze.x_mm, gaze.y_mm, 5.0, 18.0, _colour((1.0, 0.1, 0.1), 0.8))],
                )
            )
        intent = self._intent.get("pick" if state.held is None else "place")
        by_id = {o.id: o for o in state.objects}
        if intent is not None and intent.predicted_id in by_id:
            o = by_id[intent.predicted_id]
            p = next((c.probability for c in intent.candidates if c.id == o.id), 0.0)
            ring = _cube(
                o.x_mm, o.y_mm, (o.size_mm + 12, o.size_mm + 12, 1.0), _colour((1.0, 0.85, 0.0), 0.6), -0.5
            )
            entities.append(
                _entity(
                    t,
                    "prediction",
                    cubes=[ring],
                    texts=[_text(o.x_mm, o.y_mm - o.size_mm / 2 - 10, 8.0, f"{intent.action} {p:.2f}")],
                )
            )
        return {"deletions": [], "entities": entities}


def encode_scene(message: dict[str, Any]) -> bytes:
    return msgspec.json.encode(message)
