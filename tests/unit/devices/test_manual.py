"""Manual play: the game window's pointer as the tip and the gaze, its buttons and keys as the
handle. The mappings go through the same geometry that fusion uses, so fusion puts both the tip and
the gaze on the pointer; the pygame events are real pygame events."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pygame
import pytest

from devices.manual import (
    LEFT_BUTTON,
    RIGHT_BUTTON,
    TIP_Z_MM,
    gaze_ray_from_pointer,
    handle_kinds,
    mouse_eye_mm,
    pose_from_pointer,
    run_keyboard_handle,
)
from game.pointer import PointerTracker
from runtime.config import SessionConfig, load_config, robot_geometry, screen_geometry
from runtime.geometry import Pose, gaze_on_screen, look_rotation, tip_on_screen
from runtime.keys import GAME_POINTER, HANDLE_EVENTS
from runtime.messages import HandleEvent, PointerSample
from runtime.role import SessionInfo, make_context

REPO = Path(__file__).resolve().parents[3]
CONFIG = SessionConfig()
SCREEN, ROBOT = screen_geometry(CONFIG), robot_geometry(CONFIG)
EYE_MM = mouse_eye_mm(CONFIG.screen)
POINTS = [(0.0, 0.0), (442.8, 249.0), (885.6, 498.1), (100.0, 400.0), (700.0, 30.0)]


def at(x_mm: float | None, y_mm: float | None, buttons: int = 0, keys: tuple[str, ...] = ()) -> PointerSample:
    return PointerSample(t_ns=0, x_mm=x_mm, y_mm=y_mm, buttons=buttons, keys=keys)


def body(pose: object) -> Pose:
    assert hasattr(pose, "position_m") and hasattr(pose, "orientation_xyzw")
    return Pose.from_quat(pose.position_m, pose.orientation_xyzw)


@pytest.mark.parametrize("point", POINTS)
def test_the_tip_is_just_in_front_of_the_pointer(point: tuple[float, float]) -> None:
    pose = pose_from_pointer(at(*point), 5, SCREEN, ROBOT, frame_number=3, body_name="robot")
    assert pose.valid and (pose.t_ns, pose.frame_number) == (5, 3)
    assert tip_on_screen(SCREEN, ROBOT, body(pose)) == pytest.approx((*point, TIP_Z_MM), abs=1e-6)


def test_no_pointer_no_pose() -> None:
    assert not pose_from_pointer(at(None, None), 0, SCREEN, ROBOT).valid


@pytest.mark.parametrize("point", POINTS)
def test_the_gaze_meets_the_screen_at_the_pointer(point: tuple[float, float]) -> None:
    tip_pose = body(pose_from_pointer(at(*point), 0, SCREEN, ROBOT))
    ray = gaze_ray_from_pointer(at(*point), 0, SCREEN, ROBOT, tip_pose, EYE_MM)
    assert ray.valid and ray.origin_mm is not None and ray.direction is not None
    assert np.linalg.norm(ray.direction) == pytest.approx(1.0)
    hit = gaze_on_screen(SCREEN, ROBOT, tip_pose, ray.origin_mm, ray.direction)
    assert hit is not None
    assert hit[0] == pytest.approx((*point, 0.0), abs=1e-6)
    assert hit[1] == pytest.approx(np.linalg.norm(np.subtract(EYE_MM, (*point, 0.0))), rel=1e-9)


def test_the_gaze_is_on_the_pointer_for_any_robot_pose() -> None:
    """The ray is expressed in the tracker frame of the pose fusion will use, whatever it is."""
    rotation = look_rotation(np.array([0.3, -0.2, -1.0]), np.array([0.0, 1.0, 0.0]))
    pose = Pose(rotation, np.array([0.1, 1.2, 0.4]))
    ray = gaze_ray_from_pointer(at(300.0, 200.0), 0, SCREEN, ROBOT, pose, EYE_MM)
    assert ray.origin_mm is not None and ray.direction is not None
    hit = gaze_on_screen(SCREEN, ROBOT, pose, ray.origin_mm, ray.direction)
    assert hit is not None and hit[0] == pytest.approx((300.0, 200.0, 0.0), abs=1e-6)


def test_no_pointer_or_no_pose_no_gaze() -> None:
    pose = body(pose_from_pointer(at(1.0, 1.0), 0, SCREEN, ROBOT))
    for ray in (
        gaze_ray_from_pointer(at(None, None), 0, SCREEN, ROBOT, pose, EYE_MM),
        gaze_ray_from_pointer(at(1.0, 1.0), 0, SCREEN, ROBOT, None, EYE_MM),
    ):
        assert (ray.valid, ray.origin_mm, ray.direction) == (False, None, None)


@pytest.mark.parametrize(
    ("before", "after", "kinds"),
    [
        (None, at(1, 1), []),
        (at(1, 1), at(1, 1, buttons=LEFT_BUTTON), ["trigger_down"]),
        (at(1, 1, buttons=LEFT_BUTTON), at(1, 1), ["trigger_up"]),
        (at(1, 1), at(1, 1, keys=("space",)), ["trigger_down"]),
        (at(1, 1, keys=("space",)), at(1, 1, buttons=LEFT_BUTTON), []),  # still held
        (at(1, 1, buttons=LEFT_BUTTON, keys=("space",)), at(1, 1, keys=("space",)), []),
        (at(1, 1), at(1, 1, keys=("r",)), ["rotate"]),
        (at(1, 1, keys=("r",)), at(1, 1, keys=("r",)), []),  # held is one press
        (at(1, 1, keys=("r",)), at(1, 1), []),
        (at(1, 1), at(1, 1, buttons=RIGHT_BUTTON), ["rotate"]),
        (at(1, 1, keys=("r",)), at(1, 1, buttons=RIGHT_BUTTON, keys=("r",)), ["rotate"]),
        (at(1, 1), at(1, 1, buttons=LEFT_BUTTON, keys=("r",)), ["trigger_down", "rotate"]),
        (None, at(None, None, buttons=LEFT_BUTTON), ["trigger_down"]),  # outside the window too
        (at(1, 1), at(1, 1, keys=("a", "left shift")), []),
    ],
)
def test_buttons_and_keys_become_handle_events(
    before: PointerSample | None, after: PointerSample, kinds: list[str]
) -> None:
    assert handle_kinds(before, after) == kinds


SCALE = (1920 / 885.6, 1080 / 498.1)


def ev(kind: int, **attrs: object) -> pygame.event.Event:
    return pygame.event.Event(kind, **attrs)


def test_the_tracker_turns_window_events_into_samples() -> None:
    tracker = PointerTracker(SCALE)
    (frame,) = tracker.feed([], t_ns=1)
    assert (frame.x_mm, frame.y_mm, frame.buttons, frame.keys) == (None, None, 0, ())
    (frame,) = tracker.feed([ev(pygame.MOUSEMOTION, pos=(960, 540), buttons=(0, 0, 0))], t_ns=2)
    assert (frame.x_mm, frame.y_mm) == pytest.approx((442.8, 249.05))
    down, r, frame = tracker.feed(
        [
            ev(pygame.MOUSEBUTTONDOWN, pos=(0, 0), button=1),
            ev(pygame.KEYDOWN, key=pygame.K_r, mod=0, unicode="r", scancode=21),
        ],
        t_ns=3,
    )
    assert (down.x_mm, down.y_mm, down.buttons, down.keys) == (0.0, 0.0, LEFT_BUTTON, ())
    assert (r.buttons, r.keys, r.t_ns) == (LEFT_BUTTON, ("r",), 3)
    assert handle_kinds(None, down) == ["trigger_down"] and handle_kinds(down, r) == ["rotate"]
    up, frame = tracker.feed([ev(pygame.KEYUP, key=pygame.K_r, mod=0, unicode="r", scancode=21)], t_ns=4)
    assert up.keys == () and up.buttons == LEFT_BUTTON
    lost, frame = tracker.feed([ev(pygame.WINDOWFOCUSLOST), ev(pygame.WINDOWLEAVE)], t_ns=5)
    assert (lost.buttons, lost.keys) == (0, ())
    assert handle_kinds(up, lost) == ["trigger_up"]
    assert (frame.x_mm, frame.y_mm) == (None, None)
    assert tracker.feed([ev(pygame.MOUSEBUTTONDOWN, pos=(5, 5), button=4)], t_ns=6)[-1].buttons == 0  # wheel


def test_the_keyboard_handle_publishes_the_game_windows_buttons(tmp_path: Path) -> None:
    """The real backend on a real zenoh session: pointer samples in, handle events out."""
    info = SessionInfo("manualtest", time.time_ns(), 1.0, (), str(tmp_path), CONFIG.to_json())
    ctx = make_context("handle", info)
    received: list[HandleEvent] = []
    with ctx.open_bus(listen_control=False) as bus:
        bus.subscribe(HANDLE_EVENTS, received.append)
        role = threading.Thread(target=run_keyboard_handle, args=(ctx, bus))
        role.start()
        pointer = bus.publisher(GAME_POINTER)
        time.sleep(0.2)  # the role's subscriber is declared
        for t, buttons, keys in [(10, 0, ()), (20, LEFT_BUTTON, ()), (30, LEFT_BUTTON, ("r",)), (40, 0, ())]:
            pointer.publish(PointerSample(t_ns=t, x_mm=1.0, y_mm=2.0, buttons=buttons, keys=keys))
        deadline = time.monotonic() + 5
        while len(received) < 3 and time.monotonic() < deadline:
            time.sleep(0.01)
        ctx.stop.set()
        role.join(5)
    assert [(e.kind, e.t_ns, e.device_t_ns) for e in received] == [
        ("trigger_down", 20, 20),
        ("rotate", 30, 30),
        ("trigger_up", 40, 40),
    ]


def test_the_manual_config_loads() -> None:
    # load_config checks every backend name against its registry, so a missing one fails here
    config = load_config(REPO / "configs" / "manual.yaml")
    roles = config.roles
    assert roles.optitrack is not None and roles.optitrack.backend == "mouse"
    assert roles.eyetracker is not None and roles.eyetracker.backend == "mouse"
    assert roles.handle is not None and roles.handle.backend == "keyboard"
    assert roles.participant is None and config.session.time_scale == 1.0
