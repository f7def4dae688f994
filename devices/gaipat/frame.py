"""The two planes the dataset's gaze lies on, and their millimetre frames.

Both are given in the dataset as relative coordinates, 0..1 across the surface, origin at the
top-left corner, x to the right, y down. We keep that origin and those directions (the same
conventions as our own screen frame, ``docs/protocol.md``) and scale to millimetres:

- **table**: the Lego plate (the work plane), its extent from ``setup/display.csv``. That file's
  ``x_mm``/``y_mm`` columns hold centimetres despite their names (76 x 38: the README's
  "LEGO assembly surface: 76x38 cm"; a 2 x 2-stud cube is then 760 / 24 = 31.7 mm wide, as a Duplo
  cube is), hence :data:`DISPLAY_UNIT_MM`. The extent is checked to be a plausible table.
- **screen**: the instruction screen, a Dell P2416D, 527 x 296 mm active area (README), which
  ``setup/`` does not describe, hence the constants.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from devices.gaipat.errors import LayoutError
from devices.gaipat.tables import Row, read_table

#: ``setup/display.csv`` states the table's extent in centimetres (columns named ``*_mm``).
DISPLAY_UNIT_MM = 10.0
SCREEN_WIDTH_MM = 527.0
SCREEN_HEIGHT_MM = 296.0
#: A table extent outside this range means the file is not what we think it is.
PLAUSIBLE_TABLE_MM = (300.0, 2000.0)


@dataclass(frozen=True)
class PlaneFrame:
    """A rectangle in mm; relative coordinates (0..1) map onto it linearly."""

    name: str
    width_mm: float
    height_mm: float

    def __post_init__(self) -> None:
        if not (self.width_mm > 0 and self.height_mm > 0):
            raise LayoutError(f"{self.name} frame: {self.width_mm} x {self.height_mm} mm is not a rectangle")

    def to_mm(self, x: float, y: float) -> tuple[float, float]:
        return x * self.width_mm, y * self.height_mm

    def contains(self, x_mm: float, y_mm: float) -> bool:
        return 0.0 <= x_mm <= self.width_mm and 0.0 <= y_mm <= self.height_mm


SCREEN = PlaneFrame("screen", SCREEN_WIDTH_MM, SCREEN_HEIGHT_MM)


def _display_corner(row: Row) -> tuple[float, float]:
    return row.number("x_mm"), row.number("y_mm")


def table_frame(display_csv: Path) -> PlaneFrame:
    """The table's frame from ``setup/display.csv`` (its four corners); :class:`LayoutError` if unusable."""
    table = read_table(display_csv, ["x_mm", "y_mm"], _display_corner)
    if table.faults or len(table.rows) < 2:
        detail = "; ".join(map(str, table.faults)) or f"{len(table.rows)} corner rows"
        raise LayoutError(f"{display_csv}: cannot read the table's corners ({detail})")
    xs = [x for x, _ in table.records]
    ys = [y for _, y in table.records]
    width = (max(xs) - min(xs)) * DISPLAY_UNIT_MM
    height = (max(ys) - min(ys)) * DISPLAY_UNIT_MM
    low, high = PLAUSIBLE_TABLE_MM
    if not (low <= width <= high and low / 4 <= height <= high):
        raise LayoutError(
            f"{display_csv}: table extent {width:g} x {height:g} mm (columns x_mm, y_mm read as cm)"
            f" is not a plausible work surface ({low:g}..{high:g} mm wide)"
        )
    return PlaneFrame("table", width, height)
