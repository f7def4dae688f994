"""Recorder stress: the highest sustained message rate it records with zero loss.

A real session (router + recorder processes, `configs/stress.yaml`) receives RigidBodyPose samples
(about 300 bytes each) from this process at a stepped rate; each step lasts ``--seconds`` (30 by default).
The recording of each step is read back: every sample present, no sequence gap. Prints one line per
step and the maximum rate held.

    .venv/bin/python benchmarks/bench_recorder.py [--seconds 30] [--rates 10000 20000 30000 40000]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from runtime.bus import Bus, BusSettings
from runtime.clock import SessionClock
from runtime.keys import OPTITRACK_POSE
from runtime.messages import RigidBodyPose
from runtime.recording import RecordingError, read_metadata

REPO = Path(__file__).resolve().parents[1]


def run_step(rate: int, seconds: float) -> tuple[int, int, int, float]:
    """(sent, recorded, gaps, achieved send rate) for one step."""
    with tempfile.TemporaryDirectory() as tmp:
        duration = seconds + 6
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "blockcopy.cli",
                "run",
                "configs/stress.yaml",
                "--out",
                tmp,
                "--no-view",
                "--set",
                f"session.duration_s={duration}",
            ],
            cwd=REPO,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        out = Path(tmp)
        while not list(out.rglob("*.mcap")):
            if proc.poll() is not None:
                raise RuntimeError(proc.stderr.read() if proc.stderr else "session failed")
            time.sleep(0.05)
        info = json.loads(next(out.rglob("session.json")).read_text())
        settings = BusSettings(info["session_id"], tuple(info["connect"]))
        clock = SessionClock(info["epoch_ns"], info["time_scale"])
        sent = 0
        with Bus(settings, "stress", clock) as bus:
            pub = bus.publisher(OPTITRACK_POSE)
            time.sleep(1.0)
            t0 = time.monotonic()
            while (elapsed := time.monotonic() - t0) < seconds:
                due = int(elapsed * rate)
                while sent < due:
                    pub.publish(
                        RigidBodyPose(
                            t_ns=clock.now_ns(),
                            device_t_ns=sent,
                            frame_number=sent,
                            body_id=1,
                            body_name="robot",
                            position_m=(0.1, 0.2, 0.3),
                            orientation_xyzw=(0.0, 0.0, 0.0, 1.0),
                            mean_error_m=0.0001,
                            valid=True,
                        )
                    )
                    sent += 1
                time.sleep(0.001)
            achieved = sent / (time.monotonic() - t0)
        proc.wait(timeout=duration + 60)
        if proc.returncode != 0 and proc.stderr is not None:
            print("  session failed: " + proc.stderr.read()[-1500:], flush=True)
        (path,) = out.rglob("*.mcap")
        try:
            summary = json.loads(read_metadata(path)["blockcopy.summary"]["channels"])
        except (RecordingError, KeyError) as err:
            print(f"  the recording was not finished: {err}", flush=True)
            return sent, 0, 0, achieved
        pose = summary.get("bc/" + info["session_id"] + "/optitrack/pose", {"messages": 0, "gaps": 0})
        return sent, pose["messages"], pose["gaps"], achieved


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--rates", type=int, nargs="+", default=[10000, 20000, 30000, 40000, 60000])
    args = parser.parse_args()
    best = 0
    for rate in args.rates:
        sent, recorded, gaps, achieved = run_step(rate, args.seconds)
        ok = recorded == sent and gaps == 0 and achieved >= 0.98 * rate
        print(
            f"rate {rate:>6}/s for {args.seconds:.0f} s: sent {sent} (at {achieved:.0f}/s), "
            f"recorded {recorded}, gaps {gaps}: {'held' if ok else 'NOT held'}",
            flush=True,
        )
        if not ok:
            break
        best = rate
    print(f"recorder sustained rate with zero loss: {best} messages/s ({args.seconds:.0f} s per step)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
