"""Manual play: the game window's mouse is the robot's tip and the participant's gaze, its buttons
and keys are the handle.

The game window is the only window, and only the game process can read its pointer. So the game
publishes the pointer and the buttons and keys held on ``game/pointer`` (:class:`PointerSample`,
once per drawn frame and once per button or key change; :class:`PointerTracker` makes them from
pygame's events), and three device backends turn them into device samples without opening any
window:

- optitrack ``mouse`` (:func:`run_mouse_tip`): at ``rate_hz``, a pose of the robot held square to
  the screen (its -Z into the screen, +Y up the screen) with its tip :data:`TIP_Z_MM` in front of
  the pointer; ``valid`` false while the pointer is outside the window.
- eyetracker ``mouse`` (:func:`run_mouse_gaze`): at ``rate_hz``, a gaze ray from a fixed eye
  (:func:`mouse_eye_mm`: centred, :data:`EYE_DISTANCE_MM` from the screen) to the pointer,
  expressed in the tracker frame of the newest robot pose on ``optitrack/pose``, so that fusion
  puts the gaze exactly on the pointer (whichever optitrack backend runs); invalid while the
  pointer is outside the window or no valid pose has arrived.
- handle ``keyboard`` (:func:`run_keyboard_handle`): the left mouse button or Space held is the
  trigger (``trigger_down`` / ``trigger_up`` on each change); each press of R or of the right
  mouse button is a ``rotate``. Events carry the pointer sample's ``t_ns``.

So with the three together, the fused tip and gaze are both at the pointer. While the mouse moves,
the gaze may lag the pointer by one pose (a few mm); at rest they agree exactly.
"""

from __future__ import annotations

import logging
import threading
from typing import TYPE_CHECKING

import numpy as np

from runtime import keys
from runtime.bus import Bus, Inbox
from runtime.clock import Ticker
from runtime.config import ScreenSection, robot_geometry, screen_geometry
from runtime.geometry import Pose, RobotGeometry, Screen, body_pose_for_tip, look_rotation, matrix_to_quat
from runtime.keys import GAME_POINTER
from runtime.messages import GazeRay, HandleEvent, HandleKind, PointerSample, RigidBodyPose, Vec3
from runtime.role import RoleContext

if TYPE_CHECKING:
    pass  # the game window's events; the device roles never import pygame

log = logging.getLogger(__name__)

#: The pointer's stream (to join ``runtime.keys`` with :class:`PointerSample`).
#: How far in front of the screen the mouse tip is, mm (well inside the game's reach).
TIP_Z_MM = 10.0
#: How far from the screen the mouse gaze's eye is, mm.
EYE_DISTANCE_MM = 600.0
#: Mouse buttons as bits of :attr:`PointerSample.buttons` (pygame's button n is bit n - 1).
LEFT_BUTTON, MIDDLE_BUTTON, RIGHT_BUTTON = 1, 2, 4
TRIGGER_KEYS = frozenset({"space"})
ROTATE_KEYS = frozenset({"r"})


# --- the pointer → device samples -------------------------------------------------------------------


def mouse_eye_mm(screen: ScreenSection) -> Vec3:
    """Where the mouse gaze's eye is, in screen mm: centred, :data:`EYE_DISTANCE_MM` in front."""
    return (screen.width_mm / 2, screen.height_mm / 2, EYE_DISTANCE_MM)


def mouse_body_rotation(screen: Screen) -> np.ndarray:
    """The mouse robot's rotation: -Z into the screen, +Y up the screen."""
    return look_rotation(-screen.normal, -screen.y_axis)


def mouse_pose(screen: Screen, robot: RobotGeometry, x_mm: float, y_mm: float) -> Pose:
    """The body pose whose tip is :data:`TIP_Z_MM` in front of screen point ``(x_mm, y_mm)``."""
    return body_pose_for_tip(screen, robot, np.array([x_mm, y_mm, TIP_Z_MM]), mouse_body_rotation(screen))


def pose_from_pointer(
    sample: PointerSample,
    t_ns: int,
    screen: Screen,
    robot: RobotGeometry,
    frame_number: int = 0,
    body_id: int = 1,
    body_name: str = "robot",
) -> RigidBodyPose:
    """The mouse tip's pose for ``sample``; not valid (origin, identity) while the pointer is out."""
    if sample.x_mm is None or sample.y_mm is None:
        position: Vec3 = (0.0, 0.0, 0.0)
        orientation = (0.0, 0.0, 0.0, 1.0)
        valid = False
    else:
        pose = mouse_pose(screen, robot, sample.x_mm, sample.y_mm)
        p = pose.translation
        position, orientation, valid = (
            (float(p[0]), float(p[1]), float(p[2])),
            matrix_to_quat(pose.rotation),
            True,
        )
    return RigidBodyPose(
        t_ns=t_ns,
        device_t_ns=t_ns,
        frame_number=frame_number,
        body_id=body_id,
        body_name=body_name,
        position_m=position,
        orientation_xyzw=orientation,
        mean_error_m=0.0,
        valid=valid,
    )


def gaze_ray_from_pointer(
    sample: PointerSample, t_ns: int, screen: Screen, robot: RobotGeometry, body: Pose | None, eye_mm: Vec3
) -> GazeRay:
    """A gaze ray from ``eye_mm`` (screen mm) to the pointer, in the tracker frame of ``body``."""
    if sample.x_mm is None or sample.y_mm is None or body is None:
        return GazeRay(t_ns=t_ns, device_t_ns=t_ns, origin_mm=None, direction=None, valid=False)
    eye_m = screen.to_world_m(np.asarray(eye_mm, dtype=np.float64))
    target_m = screen.to_world_m(np.array([sample.x_mm, sample.y_mm, 0.0]))
    d = (target_m - eye_m) / np.linalg.norm(target_m - eye_m)
    origin, direction = robot.ray_to_tracker(body, eye_m, d)
    return GazeRay(
        t_ns=t_ns,
        device_t_ns=t_ns,
        origin_mm=(float(origin[0]), float(origin[1]), float(origin[2])),
        direction=(float(direction[0]), float(direction[1]), float(direction[2])),
        valid=True,
    )


def trigger_held(sample: PointerSample | None) -> bool:
    return sample is not None and (
        bool(sample.buttons & LEFT_BUTTON) or bool(TRIGGER_KEYS & set(sample.keys))
    )


def rotate_controls(sample: PointerSample | None) -> frozenset[str]:
    """The rotate controls held: keys by name, the right button as ``"mouse_right"``."""
    if sample is None:
        return frozenset()
    held = ROTATE_KEYS & set(sample.keys)
    return frozenset(held | ({"mouse_right"} if sample.buttons & RIGHT_BUTTON else set()))


def handle_kinds(previous: PointerSample | None, current: PointerSample) -> list[HandleKind]:
    """The handle events between two consecutive pointer samples: the trigger's change first,
    then one ``rotate`` per rotate control newly pressed."""
    kinds: list[HandleKind] = []
    was, now = trigger_held(previous), trigger_held(current)
    if now != was:
        kinds.append("trigger_down" if now else "trigger_up")
    kinds.extend("rotate" for _ in rotate_controls(current) - rotate_controls(previous))
    return kinds


# --- the backends -----------------------------------------------------------------------------------


class LatestPointer:
    """The newest pointer sample, and every sample in order, from ``game/pointer``."""

    def __init__(self, ctx: RoleContext, bus: Bus):
        self._bus = bus
        self._lock = threading.Lock()
        self.latest: PointerSample | None = None
        self.samples: Inbox[PointerSample] = Inbox()
        bus.subscribe(GAME_POINTER, self._on_sample)

    def _on_sample(self, sample: PointerSample) -> None:
        with self._lock:
            self.latest = sample
        self.samples.put(sample)

    def get(self) -> PointerSample:
        with self._lock:
            latest = self.latest
        return latest if latest is not None else PointerSample(t_ns=0, x_mm=None, y_mm=None)


def run_mouse_tip(ctx: RoleContext, bus: Bus) -> int:
    """The optitrack ``mouse`` backend: the robot's tip follows the game window's pointer."""
    cfg = ctx.config.roles.optitrack
    assert cfg is not None
    screen, robot = screen_geometry(ctx.config), robot_geometry(ctx.config)
    pointer = LatestPointer(ctx, bus)
    pub = bus.publisher(keys.OPTITRACK_POSE)
    body_id = cfg.rigid_body if isinstance(cfg.rigid_body, int) else 1
    bus.set_state("ready", "the tip follows the game window's mouse")
    ticker = Ticker(ctx.clock, cfg.rate_hz)
    frame = 0
    while not ctx.stop.is_set():
        t = ticker.wait()
        pub.publish(pose_from_pointer(pointer.get(), t, screen, robot, frame, body_id, str(cfg.rigid_body)))
        frame += 1
    return 0


def run_mouse_gaze(ctx: RoleContext, bus: Bus) -> int:
    """The eyetracker ``mouse`` backend: the gaze follows the game window's pointer."""
    cfg = ctx.config.roles.eyetracker
    assert cfg is not None
    screen, robot = screen_geometry(ctx.config), robot_geometry(ctx.config)
    eye_mm = mouse_eye_mm(ctx.config.screen)
    pointer = LatestPointer(ctx, bus)
    body: list[Pose | None] = [None]

    def on_pose(msg: RigidBodyPose) -> None:
        body[0] = Pose.from_quat(msg.position_m, msg.orientation_xyzw) if msg.valid else None

    bus.subscribe(keys.OPTITRACK_POSE, on_pose)
    pub = bus.publisher(keys.EYETRACKER_GAZE)
    bus.set_state("ready", "the gaze follows the game window's mouse")
    ticker = Ticker(ctx.clock, cfg.rate_hz)
    while not ctx.stop.is_set():
        t = ticker.wait()
        ray = gaze_ray_from_pointer(pointer.get(), t, screen, robot, body[0], eye_mm)
        if not ray.valid:
            bus.count("invalid_samples")
        pub.publish(ray)
    return 0


def run_keyboard_handle(ctx: RoleContext, bus: Bus) -> int:
    """The handle ``keyboard`` backend: the game window's buttons and keys are the handle."""
    pointer = LatestPointer(ctx, bus)
    pub = bus.publisher(keys.HANDLE_EVENTS)
    bus.set_state("ready", "trigger: left button or Space; rotate: R or right button")
    previous: PointerSample | None = None
    for batch in pointer.samples.batches(ctx.stop, timeout_s=0.05):
        for sample in batch:
            for kind in handle_kinds(previous, sample):
                pub.publish(HandleEvent(t_ns=sample.t_ns, device_t_ns=sample.t_ns, kind=kind))
            previous = sample
    return 0
