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
import queue
import threading
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import msgspec
import numpy as np

from runtime import keys
from runtime.bus import Bus
from runtime.clock import Ticker
from runtime.config import ScreenSection, robot_geometry, screen_geometry
from runtime.geometry import Pose, RobotGeometry, Screen, body_pose_for_tip, look_rotation, matrix_to_quat
from runtime.messages import GazeRay, HandleEvent, HandleKind, Message, RigidBodyPose, Vec3
from runtime.role import RoleContext

if TYPE_CHECKING:
    import pygame  # the game window's events; the device roles never import pygame

log = logging.getLogger(__name__)

#: The pointer's stream (to join ``runtime.keys`` with :class:`PointerSample`).
GAME_POINTER = ("game", "pointer")
#: How far in front of the screen the mouse tip is, mm (well inside the game's reach).
TIP_Z_MM = 10.0
#: How far from the screen the mouse gaze's eye is, mm.
EYE_DISTANCE_MM = 600.0
#: Mouse buttons as bits of :attr:`PointerSample.buttons` (pygame's button n is bit n - 1).
LEFT_BUTTON, MIDDLE_BUTTON, RIGHT_BUTTON = 1, 2, 4
TRIGGER_KEYS = frozenset({"space"})
ROTATE_KEYS = frozenset({"r"})


class PointerSample(Message, frozen=True, kw_only=True):
    """The game window's pointer and what is held, for manual play (``bc/<s>/game/pointer``).

    ``x_mm``, ``y_mm``: the pointer on the screen (screen mm), ``None`` while it is outside the
    window. ``buttons``: mouse buttons held (bit 0 left, bit 1 middle, bit 2 right). ``keys``: the
    keys held, by pygame's names (``"r"``, ``"space"``), sorted. Published by the game at its frame
    rate and on every button or key change. (To move to ``runtime/messages.py``.)
    """

    x_mm: float | None
    y_mm: float | None
    buttons: int = 0
    keys: tuple[str, ...] = ()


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


# --- the game window → pointer samples (for game/role.py) -------------------------------------------


def pointer_sample_from_pygame(
    t_ns: int,
    pos_px: tuple[int, int] | None,
    buttons: int,
    held_keys: Iterable[str],
    px_per_mm: tuple[float, float],
) -> PointerSample:
    """A pointer sample from the window's state: pointer in pixels (``None``: outside), buttons
    as bits, key names held, and the renderer's scale."""
    if pos_px is None:
        return PointerSample(t_ns=t_ns, x_mm=None, y_mm=None, buttons=buttons, keys=tuple(sorted(held_keys)))
    return PointerSample(
        t_ns=t_ns,
        x_mm=pos_px[0] / px_per_mm[0],
        y_mm=pos_px[1] / px_per_mm[1],
        buttons=buttons,
        keys=tuple(sorted(held_keys)),
    )


@dataclass
class PointerTracker:
    """Follows the window's pointer, buttons and keys from its pygame events.

    :meth:`feed` takes the events of one pump of the window and returns one sample per button or
    key change plus one for the frame. Losing the focus releases everything (the window gets no
    key-up then). ``px_per_mm``: the renderer's ``(scale_x, scale_y)``.
    """

    px_per_mm: tuple[float, float]
    pos_px: tuple[int, int] | None = None
    buttons: int = 0
    held_keys: set[str] = field(default_factory=set)

    def feed(self, events: Iterable[pygame.event.Event], t_ns: int) -> list[PointerSample]:
        import pygame

        samples = []
        for ev in events:
            if ev.type == pygame.MOUSEMOTION:
                self.pos_px = (int(ev.pos[0]), int(ev.pos[1]))
            elif ev.type in (pygame.MOUSEBUTTONDOWN, pygame.MOUSEBUTTONUP) and 1 <= ev.button <= 3:
                bit = 1 << (ev.button - 1)
                self.buttons = (
                    self.buttons | bit if ev.type == pygame.MOUSEBUTTONDOWN else self.buttons & ~bit
                )
                self.pos_px = (int(ev.pos[0]), int(ev.pos[1]))
                samples.append(self.sample(t_ns))
            elif ev.type in (pygame.KEYDOWN, pygame.KEYUP):
                name = pygame.key.name(ev.key)
                if ev.type == pygame.KEYDOWN:
                    self.held_keys.add(name)
                else:
                    self.held_keys.discard(name)
                samples.append(self.sample(t_ns))
            elif ev.type == pygame.WINDOWLEAVE:
                self.pos_px = None
            elif ev.type == pygame.WINDOWFOCUSLOST:
                self.buttons, self.held_keys = 0, set()
                samples.append(self.sample(t_ns))
        samples.append(self.sample(t_ns))
        return samples

    def sample(self, t_ns: int) -> PointerSample:
        return pointer_sample_from_pygame(t_ns, self.pos_px, self.buttons, self.held_keys, self.px_per_mm)


# --- the backends -----------------------------------------------------------------------------------


class LatestPointer:
    """The newest pointer sample, and every sample in order, from ``game/pointer``."""

    def __init__(self, ctx: RoleContext, bus: Bus):
        self._bus = bus
        self._lock = threading.Lock()
        self.latest: PointerSample | None = None
        self.samples: queue.SimpleQueue[PointerSample] = queue.SimpleQueue()
        self._decoder = msgspec.json.Decoder(PointerSample)
        # PointerSample is not in runtime.messages yet, so the bus cannot decode it: decode here.
        bus.subscribe_raw(ctx.keys.data(*GAME_POINTER), self._on_payload)

    def _on_payload(self, key: str, payload: bytes) -> None:
        try:
            sample = self._decoder.decode(payload)
        except (msgspec.ValidationError, msgspec.DecodeError) as err:
            self._bus.fault(f"rejected:{key}", f"rejected a pointer sample on {key}: {err}")
            return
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
    pub = bus.publisher(*keys.OPTITRACK_POSE, RigidBodyPose)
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

    bus.subscribe(ctx.keys.data(*keys.OPTITRACK_POSE), RigidBodyPose, on_pose)
    pub = bus.publisher(*keys.EYETRACKER_GAZE, GazeRay)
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
    pub = bus.publisher(*keys.HANDLE_EVENTS, HandleEvent)
    bus.set_state("ready", "trigger: left button or Space; rotate: R or right button")
    previous: PointerSample | None = None
    while not ctx.stop.is_set():
        try:
            sample = pointer.samples.get(timeout=0.05)
        except queue.Empty:
            continue
        for kind in handle_kinds(previous, sample):
            pub.publish(HandleEvent(t_ns=sample.t_ns, device_t_ns=sample.t_ns, kind=kind))
        previous = sample
    return 0
