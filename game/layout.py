"""Where the stock area, the workspace, the stock pieces and the pattern cells lie on the screen.

Screen millimetres: origin at the top-left corner of the active area, x right, y down. The stock is
a band along the left edge holding one piece of each type in a 2 x 2 grid; the workspace is the
rest, with the pattern centred in it.
"""

from __future__ import annotations

from dataclasses import dataclass

from game.blocks import N_BLOCK_TYPES
from game.params import GameParams

Vec2 = tuple[float, float]


@dataclass(frozen=True)
class RectMM:
    """An axis-aligned rectangle in screen mm."""

    x_mm: float
    y_mm: float
    width_mm: float
    height_mm: float

    def contains(self, x_mm: float, y_mm: float) -> bool:
        return (
            self.x_mm <= x_mm <= self.x_mm + self.width_mm and self.y_mm <= y_mm <= self.y_mm + self.height_mm
        )


@dataclass(frozen=True)
class Layout:
    """The screen geometry of one game; ``stock_centres_mm[t]`` holds the slot of block type ``t``,
    ``cell_centres_mm[i]`` the centre of cell ``i`` (row-major)."""

    screen_width_mm: float
    screen_height_mm: float
    stock_area: RectMM
    workspace: RectMM
    stock_centres_mm: tuple[Vec2, ...]
    cell_centres_mm: tuple[Vec2, ...]
    piece_mm: float

    @classmethod
    def from_params(cls, params: GameParams) -> Layout:
        stock = RectMM(0.0, 0.0, params.stock_width_mm, params.screen_height_mm)
        workspace = RectMM(
            params.stock_width_mm,
            0.0,
            params.screen_width_mm - params.stock_width_mm,
            params.screen_height_mm,
        )
        return cls(
            screen_width_mm=params.screen_width_mm,
            screen_height_mm=params.screen_height_mm,
            stock_area=stock,
            workspace=workspace,
            stock_centres_mm=_stock_centres(params, stock),
            cell_centres_mm=_cell_centres(params, workspace),
            piece_mm=params.cell_mm,
        )


def _stock_centres(params: GameParams, stock: RectMM) -> tuple[Vec2, ...]:
    half_mm = params.stock_spacing_mm / 2
    cx_mm = stock.x_mm + stock.width_mm / 2
    cy_mm = stock.y_mm + stock.height_mm / 2
    grid_cols = 2
    return tuple(
        (cx_mm + (t % grid_cols * 2 - 1) * half_mm, cy_mm + (t // grid_cols * 2 - 1) * half_mm)
        for t in range(N_BLOCK_TYPES)
    )


def _cell_centres(params: GameParams, workspace: RectMM) -> tuple[Vec2, ...]:
    left_mm = workspace.x_mm + (workspace.width_mm - params.pattern_width_mm) / 2 + params.cell_mm / 2
    top_mm = workspace.y_mm + (workspace.height_mm - params.pattern_height_mm) / 2 + params.cell_mm / 2
    pitch_mm = params.cell_pitch_mm
    return tuple(
        (left_mm + col * pitch_mm, top_mm + row * pitch_mm)
        for row in range(params.rows)
        for col in range(params.cols)
    )
