"""The Tobii backend: SDK gaze-data dictionaries → gaze rays, and the role's loop with a small fake
of the SDK module (the SDK cannot be installed here: its wheels are for CPython 3.10)."""

from __future__ import annotations

import math
import sys
import threading
import time
import types
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

from devices.backends import BackendError
from devices.tobii import gaze_ray_from_tobii, import_sdk, run_tobii, sample_t_ns
from runtime.config import SessionConfig
from runtime.keys import EYETRACKER_GAZE
from runtime.messages import GazeRay
from runtime.role import SessionInfo, make_context

NAN = float("nan")


def sdk_sample(
    left: tuple[tuple[float, float, float], tuple[float, float, float]] | None,
    right: tuple[tuple[float, float, float], tuple[float, float, float]] | None,
    pupils: tuple[float, float] = (3.0, 4.0),
    device_us: int = 813_349_118,
    system_us: int = 523_967_055_208,
) -> dict[str, Any]:
    """A gaze-data dictionary as the SDK's callback gives it (``as_dictionary=True``)."""
    sample: dict[str, Any] = {"device_time_stamp": device_us, "system_time_stamp": system_us}
    for eye, data, pupil in (("left", left, pupils[0]), ("right", right, pupils[1])):
        origin, point = data if data is not None else ((NAN, NAN, NAN), (NAN, NAN, NAN))
        valid = 0 if data is None else 1
        sample |= {
            f"{eye}_gaze_point_on_display_area": (0.5, 0.5) if valid else (NAN, NAN),
            f"{eye}_gaze_point_in_user_coordinate_system": point,
            f"{eye}_gaze_point_validity": valid,
            f"{eye}_pupil_diameter": pupil if valid else NAN,
            f"{eye}_pupil_validity": valid,
            f"{eye}_gaze_origin_in_user_coordinate_system": origin,
            f"{eye}_gaze_origin_in_trackbox_coordinate_system": (0.5, 0.5, 0.5) if valid else (NAN, NAN, NAN),
            f"{eye}_gaze_origin_validity": valid,
        }
    return sample


LEFT = ((-30.0, 10.0, 600.0), (-100.0, -50.0, 0.0))
RIGHT = ((30.0, 10.0, 600.0), (-80.0, -50.0, 0.0))


def unit(v: np.ndarray) -> tuple[float, ...]:
    return tuple(float(x) for x in v / np.linalg.norm(v))


def test_both_eyes_are_averaged() -> None:
    ray = gaze_ray_from_tobii(sdk_sample(LEFT, RIGHT), t_ns=5)
    assert ray.valid and ray.t_ns == 5
    assert ray.origin_mm == pytest.approx((0.0, 10.0, 600.0))
    assert ray.direction == pytest.approx(unit(np.array([-90.0, -50.0, 0.0]) - np.array([0.0, 10.0, 600.0])))
    assert ray.pupil_mm == pytest.approx(3.5)
    assert ray.device_t_ns == 813_349_118_000


@pytest.mark.parametrize("which", ["left", "right"])
def test_one_valid_eye_is_used_alone(which: str) -> None:
    eye = LEFT if which == "left" else RIGHT
    sample = sdk_sample(eye, None) if which == "left" else sdk_sample(None, eye)
    ray = gaze_ray_from_tobii(sample, t_ns=0)
    assert ray.valid
    assert ray.origin_mm == pytest.approx(eye[0])
    assert ray.direction == pytest.approx(unit(np.subtract(eye[1], eye[0])))
    assert ray.pupil_mm == pytest.approx(3.0 if which == "left" else 4.0)


def test_no_valid_eye_is_an_invalid_ray() -> None:
    ray = gaze_ray_from_tobii(sdk_sample(None, None), t_ns=7)
    assert (ray.valid, ray.origin_mm, ray.direction, ray.pupil_mm) == (False, None, None, None)
    assert ray.device_t_ns == 813_349_118_000


def test_nan_values_marked_valid_are_not_used() -> None:
    sample = sdk_sample(LEFT, RIGHT)
    sample["right_gaze_point_in_user_coordinate_system"] = (NAN, -50.0, 0.0)
    sample["right_pupil_diameter"] = NAN
    ray = gaze_ray_from_tobii(sample, t_ns=0)
    assert ray.origin_mm == pytest.approx(LEFT[0])  # the right eye is dropped as a whole
    assert ray.pupil_mm == pytest.approx(3.0)


def test_a_valid_gaze_point_with_an_invalid_origin_drops_the_eye() -> None:
    sample = sdk_sample(LEFT, RIGHT)
    sample["left_gaze_origin_validity"] = 0
    ray = gaze_ray_from_tobii(sample, t_ns=0)
    assert ray.origin_mm == pytest.approx(RIGHT[0])


def test_the_ray_is_json_clean() -> None:
    ray = gaze_ray_from_tobii(sdk_sample(None, RIGHT), t_ns=0)
    assert ray.valid and ray.origin_mm is not None and ray.direction is not None
    assert len(ray.origin_mm) == len(ray.direction) == 3
    assert all(math.isfinite(x) for x in (*ray.origin_mm, *ray.direction))


def test_sample_time_is_the_callback_time_minus_the_sample_age() -> None:
    # 4 ms old on the computer's clock at time scale 10 → 40 ms of session time earlier.
    assert sample_t_ns(1_000_000_000, 2_000_000, 1_996_000, 10.0) == 960_000_000
    assert sample_t_ns(1_000_000_000, 2_000_000, 2_000_001, 1.0) is None  # from the future
    assert sample_t_ns(1_000_000_000, 5_000_000, 2_000_000, 1.0) is None  # 3 s old


def test_without_the_sdk_the_error_says_how_to_install_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "tobii_research", None)  # import → ImportError
    with pytest.raises(BackendError, match=r"install blockcopy\[tobii\] on Python 3.10"):
        import_sdk()


class FakeTracker:
    """The part of ``tobii_research.EyeTracker`` the backend uses."""

    model, serial_number, address = "Pro Nano", "PN-1", "tobii-prp://fake"

    def __init__(self) -> None:
        self.callbacks: dict[str, Callable[[dict[str, Any]], None]] = {}
        self.unsubscribed: list[str] = []

    def subscribe_to(
        self, stream: str, callback: Callable[[dict[str, Any]], None], as_dictionary: bool
    ) -> None:
        assert as_dictionary
        self.callbacks[stream] = callback

    def unsubscribe_from(self, stream: str, callback: Callable[[dict[str, Any]], None]) -> None:
        self.unsubscribed.append(stream)


@pytest.fixture
def fake_sdk(monkeypatch: pytest.MonkeyPatch) -> Iterator[tuple[types.ModuleType, FakeTracker]]:
    tracker = FakeTracker()
    sdk = types.ModuleType("tobii_research")
    sdk.EYETRACKER_GAZE_DATA = "gaze"  # type: ignore[attr-defined]
    sdk.EYETRACKER_NOTIFICATION_CONNECTION_LOST = "lost"  # type: ignore[attr-defined]
    sdk.find_all_eyetrackers = lambda: [tracker]  # type: ignore[attr-defined]
    sdk.get_system_time_stamp = lambda: 523_967_060_208  # type: ignore[attr-defined]  # 5 ms later
    monkeypatch.setitem(sys.modules, "tobii_research", sdk)
    yield sdk, tracker


def test_the_role_publishes_every_sample_of_the_tracker(
    fake_sdk: tuple[types.ModuleType, FakeTracker], tmp_path: Any
) -> None:
    _, tracker = fake_sdk
    config = SessionConfig()
    # A session that has run for a second: a sample taken 5 ms ago is not from before its start.
    info = SessionInfo("tobiitest", time.time_ns() - 10**9, 1.0, (), str(tmp_path), config.to_json())
    ctx = make_context("eyetracker", info)
    received: list[GazeRay] = []
    with ctx.open_bus(listen_control=False) as bus:
        bus.subscribe(EYETRACKER_GAZE, received.append)
        role = threading.Thread(target=run_tobii, args=(ctx, bus))
        role.start()
        deadline = time.monotonic() + 5
        while "gaze" not in tracker.callbacks and time.monotonic() < deadline:
            time.sleep(0.01)
        samples = [sdk_sample(LEFT, RIGHT), sdk_sample(None, None), sdk_sample(None, RIGHT)]
        for sample in samples:
            tracker.callbacks["gaze"](sample)
        while len(received) < len(samples) and time.monotonic() < deadline:
            time.sleep(0.01)
        ctx.stop.set()
        role.join(5)
    assert [r.valid for r in received] == [True, False, True]
    assert [r.seq for r in received] == [0, 1, 2]
    assert all(r.device_t_ns == 813_349_118_000 for r in received)
    assert sorted(tracker.unsubscribed) == ["gaze", "lost"]
