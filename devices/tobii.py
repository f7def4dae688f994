"""The eye tracker's ``tobii`` backend: a Tobii Pro tracker through the Tobii Pro SDK.

The SDK (``tobii_research``, the ``blockcopy[tobii]`` extra) is imported only here, when the
backend runs. Its gaze-data callback (``as_dictionary=True``) gives, per eye (``left_`` and
``right_``): ``gaze_origin_in_user_coordinate_system`` and ``gaze_point_in_user_coordinate_system``
(mm, 3-tuples), ``gaze_origin_validity`` and ``gaze_point_validity`` (1 valid, 0 not),
``pupil_diameter`` (mm) and ``pupil_validity``; and ``device_time_stamp`` (the tracker's clock)
and ``system_time_stamp`` (the computer's clock, as ``tobii_research.get_system_time_stamp()``),
both in microseconds. Invalid values are NaN.

Mapping to :class:`~runtime.messages.GazeRay` (:func:`gaze_ray_from_tobii`):

- The user coordinate system (UCS) is the tracker's own frame in mm, which is our ``tracker`` frame
  (``robot.tracker_*`` places it on the robot).
- An eye counts when both its gaze origin and its gaze point are valid and finite. The two eyes
  are combined as the SDK's documentation does: their mean when both count, else the one that does.
  ``origin_mm`` is the combined gaze origin; ``direction`` the unit vector from it to the combined
  gaze point. With no eye, the sample is invalid with ``None`` fields.
- ``pupil_mm``: the mean of the valid, finite pupil diameters (``None`` if there is none).
- ``device_t_ns``: ``device_time_stamp`` × 1000.
- ``t_ns``: when the sample was taken, on the session clock: the session time of the callback
  minus the sample's age on the computer's clock (now minus ``system_time_stamp``, scaled by
  ``time_scale``). An age outside 0–1 s means the clocks disagree; the callback's time is used and
  the sample counted in ``tobii_clock_outliers``.

The role uses the first tracker the SDK finds (logging its model, serial number and address),
retrying every second until one is found. The callback only queues the sample; the role's loop
publishes it.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from types import ModuleType
from typing import Any

import numpy as np

from devices.backends import BackendError
from runtime import keys
from runtime.bus import Bus, Inbox
from runtime.messages import GazeRay, Vec3
from runtime.role import RoleContext

log = logging.getLogger(__name__)

EYES = ("left", "right")
VALID = 1
#: A sample older than this (computer clock) when its callback runs means the clocks disagree.
MAX_AGE_NS = 1_000_000_000
RETRY_S = 1.0
#: Longest the loop waits for a sample before it looks at the stop signal again (real seconds).
POLL_S = 0.1


def _finite_vec3(value: Any) -> np.ndarray | None:
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    return v if v.shape == (3,) and bool(np.all(np.isfinite(v))) else None


def _eye(sample: Mapping[str, Any], eye: str) -> tuple[np.ndarray, np.ndarray] | None:
    """The eye's gaze origin and gaze point (UCS mm), or ``None`` when either is not usable."""
    if (
        sample.get(f"{eye}_gaze_origin_validity") != VALID
        or sample.get(f"{eye}_gaze_point_validity") != VALID
    ):
        return None
    origin = _finite_vec3(sample.get(f"{eye}_gaze_origin_in_user_coordinate_system"))
    point = _finite_vec3(sample.get(f"{eye}_gaze_point_in_user_coordinate_system"))
    return None if origin is None or point is None else (origin, point)


def _pupil_mm(sample: Mapping[str, Any]) -> float | None:
    values = []
    for eye in EYES:
        d = sample.get(f"{eye}_pupil_diameter")
        if sample.get(f"{eye}_pupil_validity") == VALID and isinstance(d, int | float) and math.isfinite(d):
            values.append(float(d))
    return sum(values) / len(values) if values else None


def _vec3(a: np.ndarray) -> Vec3:
    return (float(a[0]), float(a[1]), float(a[2]))


def gaze_ray_from_tobii(sample: Mapping[str, Any], t_ns: int) -> GazeRay:
    """One SDK gaze-data dictionary as a gaze ray in the tracker frame, taken at ``t_ns``."""
    device_t_ns = int(sample["device_time_stamp"]) * 1000
    pupil = _pupil_mm(sample)
    eyes = [e for e in (_eye(sample, eye) for eye in EYES) if e is not None]
    if eyes:
        origin = np.mean([o for o, _ in eyes], axis=0)
        point = np.mean([p for _, p in eyes], axis=0)
        length = float(np.linalg.norm(point - origin))
        if length > 1e-9:
            return GazeRay(
                t_ns=t_ns,
                device_t_ns=device_t_ns,
                origin_mm=_vec3(origin),
                direction=_vec3((point - origin) / length),
                valid=True,
                pupil_mm=pupil,
            )
    return GazeRay(
        t_ns=t_ns, device_t_ns=device_t_ns, origin_mm=None, direction=None, valid=False, pupil_mm=pupil
    )


def sample_t_ns(
    now_session_ns: int, now_system_us: int, sample_system_us: int, time_scale: float
) -> int | None:
    """The session time a sample was taken, from its age on the computer's clock; ``None`` when
    that age is outside 0 – :data:`MAX_AGE_NS` (the clocks disagree)."""
    age_ns = (now_system_us - sample_system_us) * 1000
    if not 0 <= age_ns <= MAX_AGE_NS:
        return None
    return now_session_ns - round(age_ns * time_scale)


def import_sdk() -> ModuleType:
    """The Tobii Pro SDK module, or a :class:`BackendError` that says how to install it."""
    try:
        import tobii_research
    except ImportError as err:
        raise BackendError(
            "eyetracker: the tobii backend needs the Tobii Pro SDK (tobii_research), which is not "
            f"installed ({err}): install blockcopy[tobii] on Python 3.10 (its wheels are cp310 only)"
        ) from err
    return tobii_research


def find_tracker(sdk: ModuleType, ctx: RoleContext, bus: Bus) -> Any | None:
    """The first tracker the SDK finds, retrying every second; ``None`` if the role was stopped."""
    attempts = 0
    while not ctx.stop.is_set():
        trackers = list(sdk.find_all_eyetrackers())
        if trackers:
            tracker = trackers[0]
            log.info("Tobii %s, serial %s at %s", tracker.model, tracker.serial_number, tracker.address)
            return tracker
        if attempts % 30 == 0:
            log.warning(
                "no Tobii eye tracker found (attempt %d); retrying every %.0f s", attempts + 1, RETRY_S
            )
        attempts += 1
        bus.count("tobii_search_retries")
        bus.set_state("starting", "waiting for a Tobii eye tracker")
        ctx.wait_stop(RETRY_S)
    return None


def run_tobii(ctx: RoleContext, bus: Bus) -> int:
    """The ``tobii`` backend: publish every gaze sample of the first tracker found."""
    sdk = import_sdk()
    tracker = find_tracker(sdk, ctx, bus)
    if tracker is None:
        return 0
    inbox: Inbox[tuple[dict[str, Any], int, int]] = Inbox()

    def on_gaze(sample: dict[str, Any]) -> None:  # the SDK's thread: only queue
        inbox.put((sample, ctx.clock.now_ns(), int(sdk.get_system_time_stamp())))

    def on_lost(data: object) -> None:
        bus.fault("tobii_connection_lost", f"eyetracker: lost the connection to {tracker.address}")

    pub = bus.publisher(keys.EYETRACKER_GAZE)
    tracker.subscribe_to(sdk.EYETRACKER_GAZE_DATA, on_gaze, as_dictionary=True)
    tracker.subscribe_to(sdk.EYETRACKER_NOTIFICATION_CONNECTION_LOST, on_lost, as_dictionary=True)
    try:
        bus.set_state("ready", f"Tobii {tracker.model} {tracker.serial_number}")
        for batch in inbox.batches(ctx.stop, timeout_s=POLL_S):
            for sample, now_ns, now_us in batch:
                pub.publish(to_message(sample, now_ns, now_us, ctx.clock.time_scale, bus))
    finally:
        tracker.unsubscribe_from(sdk.EYETRACKER_NOTIFICATION_CONNECTION_LOST, on_lost)
        tracker.unsubscribe_from(sdk.EYETRACKER_GAZE_DATA, on_gaze)
    return 0


def to_message(sample: Mapping[str, Any], now_ns: int, now_us: int, time_scale: float, bus: Bus) -> GazeRay:
    t_ns = sample_t_ns(now_ns, now_us, int(sample["system_time_stamp"]), time_scale)
    if t_ns is None:
        bus.count("tobii_clock_outliers")
        t_ns = now_ns
    ray = gaze_ray_from_tobii(sample, t_ns)
    if not ray.valid:
        bus.count("invalid_samples")
    return ray
