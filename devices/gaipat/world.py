"""The figure's world in our terms: blocks (``block/<n>``), destinations (``cell/<step>``) and which
block rests on which destination.

- A **destination** is where a step of the figure's instructions puts its block
  (``setup/instructions_<figure>.csv``: ``destin_*`` corners and level). Step 0 is placed by the
  experimenter before the start, so ``cell/0`` is complete from the first state on.
- A block **rests on** a destination when it is not held, has the destination's level, and its
  centre is within :data:`PLACE_TOLERANCE_MM` of the destination's centre (the nearest such
  destination if several). In the 24 participants here a release lands 0, 15.8 or 31.7 mm from the
  nearest destination of its level, or 237 mm and more (put back or set aside): the tolerance sits
  in that gap.
- ``block_type`` is colour x shape: ``2 * colour + shape``, colours blue, red, green, yellow
  (0..3), shapes cube, brick (0, 1), so 0..7; blocks of one type are interchangeable.
- ``orientation`` is 0 when the footprint's long side runs along y (how bricks lie in storage and
  in most steps), 1 along x; cubes are 0.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from devices.gaipat.errors import LayoutError
from devices.gaipat.frame import PlaneFrame
from devices.gaipat.records import BlockInfo, BlockPose, Corners, Instruction

COLOURS = ("blue", "red", "green", "yellow")
SHAPES = ("cube", "brick")
#: Between the 31.7 mm and 237 mm releases seen in the data (1.5 Duplo cube widths).
PLACE_TOLERANCE_MM = 48.0


def block_id(block: int) -> str:
    return f"block/{block}"


def cell_id(step: int) -> str:
    return f"cell/{step}"


def block_type(info: BlockInfo) -> int:
    """``2 * colour + shape``; :class:`LayoutError` for a colour or shape the dataset does not use."""
    if info.color not in COLOURS or info.shape not in SHAPES:
        raise LayoutError(
            f"block {info.id}: colour {info.color!r} / shape {info.shape!r}, expected {COLOURS} / {SHAPES}"
        )
    return 2 * COLOURS.index(info.color) + SHAPES.index(info.shape)


@dataclass(frozen=True)
class Footprint:
    """A block's or destination's rectangle on the table, in table mm."""

    x_mm: float
    y_mm: float
    width_mm: float
    height_mm: float

    @classmethod
    def of(cls, corners: Corners, frame: PlaneFrame) -> Footprint:
        points = [frame.to_mm(x, y) for x, y in corners]
        xs = [p[0] for p in points]
        ys = [p[1] for p in points]
        return cls(sum(xs) / 4, sum(ys) / 4, max(xs) - min(xs), max(ys) - min(ys))

    @property
    def size_mm(self) -> float:
        """The long side (a brick's 63 mm, a cube's 32 mm)."""
        return max(self.width_mm, self.height_mm)

    @property
    def orientation(self) -> int:
        return 1 if self.width_mm > 1.25 * self.height_mm else 0

    def distance_mm(self, other: Footprint) -> float:
        return math.hypot(self.x_mm - other.x_mm, self.y_mm - other.y_mm)


@dataclass(frozen=True)
class Cell:
    """The destination of one step."""

    step: int
    block: int
    level: int
    footprint: Footprint
    block_type: int

    @property
    def id(self) -> str:
        return cell_id(self.step)


@dataclass(frozen=True)
class Figure:
    """One figure: its index among the figures, its destinations, the blocks and the table frame."""

    name: str
    index: int
    cells: tuple[Cell, ...]
    blocks: dict[int, BlockInfo]
    types: dict[int, int]
    frame: PlaneFrame

    @classmethod
    def build(
        cls,
        name: str,
        index: int,
        steps: Iterable[Instruction],
        blocks: dict[int, BlockInfo],
        frame: PlaneFrame,
    ) -> Figure:
        types = {b: block_type(info) for b, info in blocks.items()}
        cells = []
        for step in steps:
            if step.block not in blocks:
                raise LayoutError(
                    f"figure {name!r} step {step.step}: block {step.block} is not in blocks.csv"
                )
            fp = Footprint.of(step.destination, frame)
            cells.append(Cell(step.step, step.block, step.destination_level, fp, types[step.block]))
        return cls(name, index, tuple(cells), blocks, types, frame)

    def nearest_cell(self, pose: BlockPose) -> Cell | None:
        """The destination of ``pose``'s level nearest to it, if within the tolerance."""
        fp = Footprint.of(pose.corners, self.frame)
        best: tuple[float, Cell] | None = None
        for cell in self.cells:
            if cell.level == pose.level:
                d = fp.distance_mm(cell.footprint)
                if d <= PLACE_TOLERANCE_MM and (best is None or d < best[0]):
                    best = (d, cell)
        return None if best is None else best[1]

    def resting(self, blocks: dict[int, BlockPose]) -> dict[int, Cell]:
        """Every block that rests on a destination, and that destination."""
        found = {}
        for b, pose in blocks.items():
            if not pose.held:
                cell = self.nearest_cell(pose)
                if cell is not None:
                    found[b] = cell
        return found
