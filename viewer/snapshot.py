"""Draw one ``/scene/update`` message of a recording as Foxglove's 3D panel shows it from the front:
``python -m viewer.snapshot RECORDING OUT.png [--at SECONDS]``.

Each entity's cubes (rectangles), spheres (discs) and texts, at their poses in the ``screen``
frame (x right, y down, metres), with their colours, drawn back to front by their z. For a
picture in the docs where no display (and so no Foxglove app) is at hand; ``--at``: seconds
after the recording's first scene message (default: its middle).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from mcap.reader import make_reader

from runtime.scene import SCENE_UPDATE_TOPIC


def scene_updates(path: Path) -> list[tuple[int, dict[str, Any]]]:
    with path.open("rb") as f:
        return [
            (m.log_time, json.loads(m.data))
            for _, _, m in make_reader(f).iter_messages(topics=[SCENE_UPDATE_TOPIC])
        ]


def draw(update: dict[str, Any], out: Path, title: str = "") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    fig, ax = plt.subplots(figsize=(12, 7))
    shapes: list[tuple[float, Any]] = []
    texts: list[dict[str, Any]] = []
    for entity in update["entities"]:
        for cube in entity["cubes"]:
            p, s, c = cube["pose"]["position"], cube["size"], cube["color"]
            rect = Rectangle(
                (p["x"] - s["x"] / 2, p["y"] - s["y"] / 2),
                s["x"],
                s["y"],
                facecolor=(c["r"], c["g"], c["b"], c["a"]),
                edgecolor=(1, 1, 1, 0.3),
                linewidth=0.5,
            )
            shapes.append((p["z"], rect))
        for sphere in entity["spheres"]:
            p, s, c = sphere["pose"]["position"], sphere["size"], sphere["color"]
            shapes.append(
                (p["z"], Circle((p["x"], p["y"]), s["x"] / 2, color=(c["r"], c["g"], c["b"], c["a"])))
            )
        texts += entity["texts"]
    for _, shape in sorted(shapes, key=lambda zs: zs[0]):
        ax.add_patch(shape)
    for t in texts:
        p = t["pose"]["position"]
        ax.text(p["x"], p["y"], t["text"], color="white", fontsize=7, ha="center", va="center")
    screen = next(e for e in update["entities"] if e["id"] == "screen")["cubes"][0]
    w, h = screen["size"]["x"], screen["size"]["y"]
    ax.set_xlim(-0.02, w + 0.02)
    ax.set_ylim(h + 0.02, -0.02)  # y down the screen, as the panel shows it from the front
    ax.set_aspect("equal")
    ax.set_facecolor("#15151a")
    ax.set_xlabel("x (m, frame screen)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or "/scene/update", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("recording", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--at", type=float, help="seconds after the first scene message")
    args = parser.parse_args(argv)
    updates = scene_updates(args.recording)
    if not updates:
        parser.error(f"{args.recording} has no {SCENE_UPDATE_TOPIC} messages")
    t0 = updates[0][0]
    at_ns = t0 + round(args.at * 1e9) if args.at is not None else (t0 + updates[-1][0]) // 2
    t, update = min(updates, key=lambda u: abs(u[0] - at_ns))
    draw(update, args.out, f"{args.recording.name}: /scene/update at {(t - t0) / 1e9:.1f} s")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
