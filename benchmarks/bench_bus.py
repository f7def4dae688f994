"""CPU per message on the bus, one zenoh sample per message against batches (``publish_many``).

A publisher (this process) sends 120 Hz poses at time scale 20 (2,400 a real second) through a
router to a subscriber process (``Bus.subscribe``, decoding and validating each message), as the
simulated OptiTrack sends them to fusion: once one sample per message, once in batches of five
(what the device's ``Ticker.wait_many`` gives at 2 ms a wake). Printed: the CPU seconds per
message of the publisher and of the subscriber process (zenoh's threads included), each way,
and their ratio, median of three rounds in one run (this machine is shared: compare the ratio).

    .venv/bin/python benchmarks/bench_bus.py
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from runtime.bus import Bus, BusSettings, zenoh_config  # noqa: E402
from runtime.clock import SessionClock  # noqa: E402
from runtime.messages import RigidBodyPose  # noqa: E402
from tests.support.roles import free_port  # noqa: E402
from tests.support.samples import sample_message  # noqa: E402

N = 12_000  # 5 s at 2,400 a second
RATE_HZ = 2_400
BATCH = 5
ROUNDS = 3
KEY = ("optitrack", "pose")


def router(endpoint: str) -> None:
    import zenoh

    with zenoh.open(zenoh_config("router", [endpoint], [])):
        sys.stdin.read()  # until the benchmark closes it


def subscriber(endpoint: str, n: int) -> None:
    """Take ``n`` poses; print the CPU seconds this process spent from the first to the last."""
    from runtime.streams import Stream

    got: list[float] = []
    bus = Bus(BusSettings("bench", (endpoint,)), "fusion", SessionClock(time.time_ns()), serve_clock=True)
    with bus:
        bus.subscribe(Stream(*KEY, RigidBodyPose), lambda m: got.append(time.process_time()))
        print("ready", flush=True)
        while len(got) < n:
            time.sleep(0.05)
    print(f"{got[-1] - got[0]:.6f}", flush=True)


def one_round(endpoint: str, batch: int) -> tuple[float, float]:
    sub = subprocess.Popen(
        [sys.executable, __file__, "subscriber", endpoint, str(N)],
        stdout=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    assert sub.stdout is not None and sub.stdout.readline().strip() == "ready"
    pose = sample_message(RigidBodyPose)
    assert isinstance(pose, RigidBodyPose)
    with Bus(
        BusSettings("bench", (endpoint,)), "optitrack", SessionClock(time.time_ns()), serve_clock=True
    ) as bus:
        pub = bus.publisher_at(bus.keys.data(*KEY), RigidBodyPose)
        time.sleep(1.0)  # the subscription reaches the publisher
        start, cpu = time.perf_counter(), time.process_time()
        for i in range(0, N, batch):
            due = start + (i + batch) / RATE_HZ
            if (wait := due - time.perf_counter()) > 0:
                time.sleep(wait)
            msgs = [pose] * min(batch, N - i)
            if batch == 1:
                pub.publish(msgs[0])
            else:
                pub.publish_many(msgs)
        pub_cpu = time.process_time() - cpu
        out, _ = sub.communicate(timeout=120)
    return pub_cpu / N, float(out.split()[-1]) / N


def main() -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    hub = subprocess.Popen([sys.executable, __file__, "router", endpoint], stdin=subprocess.PIPE, cwd=ROOT)
    time.sleep(1.0)
    try:
        results: dict[int, list[tuple[float, float]]] = {1: [], BATCH: []}
        for _ in range(ROUNDS):
            for batch in results:
                results[batch].append(one_round(endpoint, batch))
    finally:
        assert hub.stdin is not None
        hub.stdin.close()
        hub.wait(timeout=10)
    med = {
        b: (statistics.median(p for p, _ in r), statistics.median(s for _, s in r))
        for b, r in results.items()
    }
    (p1, s1), (pb, sb) = med[1], med[BATCH]
    print(f"{RATE_HZ} poses a second, {N} per round, median of {ROUNDS}: CPU per message")
    print(f"  one sample each:    publisher {p1 * 1e6:6.1f} us, subscriber {s1 * 1e6:6.1f} us")
    print(f"  batches of {BATCH}:      publisher {pb * 1e6:6.1f} us, subscriber {sb * 1e6:6.1f} us")
    print(f"  ratio (one / batch): publisher {p1 / pb:.2f}x, subscriber {s1 / sb:.2f}x")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "router":
        router(sys.argv[2])
    elif len(sys.argv) > 1 and sys.argv[1] == "subscriber":
        subscriber(sys.argv[2], int(sys.argv[3]))
    else:
        main()
