"""Per-sample cost of the simulated devices' hot path: one motion-capture pose (sampled and encoded),
and one wake's ticks sampled at once against one by one.

At time scale 20 the simulated OptiTrack makes 2,400 poses per real second, so this cost decides
whether a loaded machine keeps up. Printed beside the same path with ``np.cross`` (what it used),
as a ratio in one run, median of five rounds.

    .venv/bin/python benchmarks/bench_devices.py
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from devices import simulated
from devices.optitrack import robot_geometry, screen_geometry
from devices.participant.tracks import TipTrack
from runtime import geometry
from runtime.config import load_config
from runtime.messages import encode

N = 5_000
ROUNDS = 5


def per_sample_us() -> float:
    cfg = load_config(Path(__file__).resolve().parent.parent / "configs" / "ci.yaml", [])
    mocap = simulated.SimulatedMocap(screen_geometry(cfg), robot_geometry(cfg), seed=3)
    track = TipTrack()
    t0 = time.perf_counter()
    for k in range(N):
        t = 1_000_000_000 + k * 8_333_333
        p, o, v = mocap.sample(track, t)
        encode(simulated.simulated_pose(t, k, 1, "robot", p, o, v, 0))
    return (time.perf_counter() - t0) / N * 1e6


def with_cross(cross: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> float:
    saved = geometry.cross3, simulated.cross3
    geometry.cross3 = simulated.cross3 = cross  # type: ignore[assignment]
    try:
        return per_sample_us()
    finally:
        geometry.cross3, simulated.cross3 = saved


def per_wake_us(ticks: int) -> tuple[float, float]:
    """What the live OptiTrack pays for one wake of ``ticks`` ticks: all sampled at once
    (``sample_many``, as it does) and one by one (``sample``, as it did), in µs per wake."""
    cfg = load_config(Path(__file__).resolve().parent.parent / "configs" / "ci.yaml", [])
    mocap = simulated.SimulatedMocap(screen_geometry(cfg), robot_geometry(cfg), seed=3)
    track, wakes = TipTrack(), N // ticks
    t0 = time.perf_counter()
    for w in range(wakes):
        mocap.sample_many(track, 1_000_000_000 + (w * ticks + np.arange(ticks, dtype=np.int64)) * 8_333_333)
    t1 = time.perf_counter()
    for w in range(wakes):
        for k in range(ticks):
            mocap.sample(track, 1_000_000_000 + (w * ticks + k) * 8_333_333)
    t2 = time.perf_counter()
    return (t1 - t0) / wakes * 1e6, (t2 - t1) / wakes * 1e6


def main() -> None:
    ours, numpy_cross = [], []
    for _ in range(ROUNDS):
        ours.append(with_cross(geometry.cross3))
        numpy_cross.append(with_cross(np.cross))
    a, b = statistics.median(ours), statistics.median(numpy_cross)
    print(f"simulated mocap pose: {a:.1f} us/sample (np.cross: {b:.1f} us/sample, {b / a:.1f}x)")
    for ticks in (1, 12, 24):  # a wake at 1x, at 20x (5 ms), at 10x (10 ms)
        rounds = [per_wake_us(ticks) for _ in range(ROUNDS)]
        many, one = statistics.median(r[0] for r in rounds), statistics.median(r[1] for r in rounds)
        print(f"a wake of {ticks} ticks: {many:.0f} us at once, {one:.0f} us one by one ({one / many:.2f}x)")


if __name__ == "__main__":
    main()
