"""The block-copy game's parameters: task size, gripper timing, tolerances and screen layout."""

from __future__ import annotations

from dataclasses import dataclass

from game.blocks import N_BLOCK_TYPES
from game.errors import GameParamsError


@dataclass(frozen=True)
class GameParams:
    """Every tunable number of one block-copy trial, checked on construction.

    The trial's seed is not a parameter: it is passed to the engine with each trial.
    Defaults follow the paper (24 cells, 5 pre-completed, a 1.3 s gripper, a 40-inch 16:9 TV).
    """

    #: Width of the screen's active area, mm (a 40-inch 16:9 TV).
    screen_width_mm: float = 885.6
    #: Height of the screen's active area, mm.
    screen_height_mm: float = 498.1
    #: Rows of the pattern.
    rows: int = 4
    #: Columns of the pattern; rows * cols must be a multiple of the 4 block types.
    cols: int = 6
    #: Pattern cells that are complete when the trial starts (chosen at random from the seed).
    pre_completed: int = 5
    #: Duration of the gripper's closing or opening animation, s.
    gripper_s: float = 1.3
    #: A trigger pull picks the nearest present stock piece whose centre is within this distance, mm.
    pick_radius_mm: float = 45.0
    #: A trigger release drops the piece on the nearest cell whose centre is within this distance, mm.
    place_radius_mm: float = 35.0
    #: The tip must be at most this far in front of the screen to pick or place, mm.
    max_tip_distance_mm: float = 150.0
    #: Edge length of a pattern cell and of a stock piece, mm.
    cell_mm: float = 65.0
    #: Gap between neighbouring pattern cells, mm.
    cell_gap_mm: float = 12.0
    #: Width of the stock area, a band along the screen's left edge, mm.
    stock_width_mm: float = 330.0
    #: Distance between neighbouring stock piece centres (a 2 x 2 grid), mm.
    stock_spacing_mm: float = 165.0

    def __post_init__(self) -> None:
        _check_positive(self, "screen_width_mm", "screen_height_mm", "rows", "cols", "gripper_s")
        _check_positive(self, "pick_radius_mm", "place_radius_mm", "max_tip_distance_mm", "cell_mm")
        _check_positive(self, "stock_width_mm", "stock_spacing_mm")
        if self.cell_gap_mm < 0:
            raise GameParamsError(f"cell_gap_mm: {self.cell_gap_mm!r}, expected >= 0")
        if self.n_cells % N_BLOCK_TYPES:
            raise GameParamsError(
                f"rows * cols: {self.rows} * {self.cols} = {self.n_cells}, "
                f"expected a multiple of {N_BLOCK_TYPES} (an even count of each block type)"
            )
        if not 0 <= self.pre_completed < self.n_cells:
            raise GameParamsError(f"pre_completed: {self.pre_completed!r}, expected 0..{self.n_cells - 1}")
        self._check_fits()

    def _check_fits(self) -> None:
        if self.stock_spacing_mm < self.cell_mm:
            raise GameParamsError(
                f"stock_spacing_mm: {self.stock_spacing_mm!r}, expected >= cell_mm ({self.cell_mm}) "
                "so stock pieces do not overlap"
            )
        stock_extent_mm = self.stock_spacing_mm + self.cell_mm
        if stock_extent_mm > min(self.stock_width_mm, self.screen_height_mm):
            raise GameParamsError(
                f"stock_spacing_mm + cell_mm = {stock_extent_mm} mm, expected <= stock_width_mm "
                f"({self.stock_width_mm}) and <= screen_height_mm ({self.screen_height_mm})"
            )
        workspace_width_mm = self.screen_width_mm - self.stock_width_mm
        if self.pattern_width_mm > workspace_width_mm or self.pattern_height_mm > self.screen_height_mm:
            raise GameParamsError(
                f"pattern of {self.pattern_width_mm} x {self.pattern_height_mm} mm does not fit the "
                f"workspace of {workspace_width_mm} x {self.screen_height_mm} mm "
                "(reduce cell_mm, cell_gap_mm, rows, cols or stock_width_mm)"
            )

    @property
    def n_cells(self) -> int:
        """Cells in the pattern."""
        return self.rows * self.cols

    @property
    def to_place(self) -> int:
        """Pieces the participant places in a trial (cells not pre-completed)."""
        return self.n_cells - self.pre_completed

    @property
    def gripper_ns(self) -> int:
        """The gripper animation's duration in integer nanoseconds."""
        return round(self.gripper_s * 1e9)

    @property
    def cell_pitch_mm(self) -> float:
        """Distance between neighbouring cell centres."""
        return self.cell_mm + self.cell_gap_mm

    @property
    def pattern_width_mm(self) -> float:
        return self.cols * self.cell_mm + (self.cols - 1) * self.cell_gap_mm

    @property
    def pattern_height_mm(self) -> float:
        return self.rows * self.cell_mm + (self.rows - 1) * self.cell_gap_mm


def _check_positive(params: GameParams, *names: str) -> None:
    for name in names:
        value = getattr(params, name)
        if not value > 0:
            raise GameParamsError(f"{name}: {value!r}, expected > 0")
