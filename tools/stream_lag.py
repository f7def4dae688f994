"""How far behind each stream of a recording ran: when the recorder got a sample against its time.

    .venv/bin/python tools/stream_lag.py RECORDING.mcap [--parts 5]

For every channel, the median of (log time - the message's ``t_ns``) over each fifth of the trial
(``--parts``), in real milliseconds (session time over the recording's time scale), and for
``game/state`` also how old the game's newest tip sample was (``t_ns - tip_t_ns``). A stream that
keeps up stays within milliseconds from start to end; one whose lag grows from part to part fell
behind for good (a machine that cannot keep up with the time scale).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from runtime.messages import GameState
from runtime.recording import read_messages, read_metadata

TIP_AGE = "game/state: age of its tip"


def lags(path: Path, parts: int) -> tuple[float, dict[str, list[float | None]]]:
    scale = float(read_metadata(path).get("blockcopy.session", {}).get("time_scale", "1"))
    rows: list[tuple[int, str, float]] = []
    for r in read_messages(path, log_time_order=False):
        channel = r.key.split("/", 2)[-1]
        rows.append((r.log_time_ns, channel, (r.log_time_ns - r.message.t_ns) / scale / 1e6))
        m = r.message
        if isinstance(m, GameState) and m.tip_t_ns is not None:
            rows.append((r.log_time_ns, TIP_AGE, (m.t_ns - m.tip_t_ns) / scale / 1e6))
    start, end = min(t for t, _, _ in rows), max(t for t, _, _ in rows)
    span = max(1, end - start)
    binned: dict[str, list[list[float]]] = defaultdict(lambda: [[] for _ in range(parts)])
    for t, channel, lag in rows:
        binned[channel][min(parts - 1, (t - start) * parts // span)].append(lag)
    return scale, {
        c: [statistics.median(b) if b else None for b in bins] for c, bins in sorted(binned.items())
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("recording", type=Path)
    parser.add_argument("--parts", type=int, default=5)
    args = parser.parse_args()
    scale, table = lags(args.recording, args.parts)
    print(f"{args.recording.name} (time scale {scale:g}): median lag, real ms, per part of the trial")
    print(f"| stream | {' | '.join(f'part {k + 1}' for k in range(args.parts))} |")
    print(f"| --- |{' --- |' * args.parts}")
    for channel, medians in table.items():
        cells = " | ".join("" if m is None else f"{m:.0f}" for m in medians)
        print(f"| {channel} | {cells} |")


if __name__ == "__main__":
    main()
