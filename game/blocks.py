"""The four black-and-white block types and their orientations.

Each type's black region is a polygon in the unit square (x right, y down, as on the screen), given
at orientation 0. None of the four has a rotational symmetry, so all four quarter turns look
different and a cell matches only a piece of the same type in the same orientation.
"""

from __future__ import annotations

from typing import TypeAlias

Point: TypeAlias = tuple[float, float]

N_BLOCK_TYPES = 4
N_ORIENTATIONS = 4

#: The black region of each type at orientation 0.
BLACK_REGIONS: dict[int, tuple[Point, ...]] = {
    0: ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)),  # diagonal half: the top-left triangle
    1: ((0.0, 0.0), (0.5, 0.0), (0.5, 1.0), (0.0, 1.0)),  # side half: the left half
    2: ((0.0, 0.0), (0.5, 0.0), (0.5, 0.5), (0.0, 0.5)),  # one quarter: the top-left quadrant
    3: ((0.0, 0.0), (1.0, 0.0), (1.0, 0.5), (0.5, 0.5), (0.5, 1.0), (0.0, 1.0)),  # three quarters
}

BLOCK_NAMES: dict[int, str] = {0: "diagonal half", 1: "side half", 2: "one quarter", 3: "three quarters"}


def rotate_cw(orientation: int, quarter_turns: int = 1) -> int:
    """The orientation after ``quarter_turns`` clockwise quarter turns."""
    return (orientation + quarter_turns) % N_ORIENTATIONS


def black_polygon(block_type: int, orientation: int) -> tuple[Point, ...]:
    """The black region of a block in the unit square, turned ``orientation`` quarter turns clockwise."""
    points = BLACK_REGIONS[block_type]
    for _ in range(orientation % N_ORIENTATIONS):
        # A clockwise quarter turn about the centre, with y pointing down: (x, y) -> (1 - y, x).
        points = tuple((1.0 - y, x) for x, y in points)
    return points
