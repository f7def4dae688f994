"""The renderer, on real pygame surfaces with the SDL dummy video driver."""

from __future__ import annotations

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

from pathlib import Path

import msgspec
import pygame
import pytest

from game.engine import BlockCopyGame
from game.params import GameParams
from game.render import GameWindow, Renderer, save_png
from runtime.messages import GameState


@pytest.fixture
def game() -> BlockCopyGame:
    game = BlockCopyGame(GameParams(), seed=1, trial=2)
    game.start(0)
    return game


def holding_state(game: BlockCopyGame) -> GameState:
    x_mm, y_mm = game.layout.stock_centres_mm[0]
    game.set_tip(x_mm, y_mm, 20.0, 1)
    game.handle("trigger_down", 2, 1)
    game.set_tip(500.0, 60.0, 20.0, 2 + game.params.gripper_ns)
    return game.state_message(2 + game.params.gripper_ns, highlight_id="cell/0")


def test_screenshot_has_the_configured_size_and_area_tints(game: BlockCopyGame, tmp_path: Path) -> None:
    renderer = Renderer(game.layout, (1920, 1080))
    path = save_png(renderer.render(holding_state(game)), tmp_path / "shots" / "frame.png")
    image = pygame.image.load(str(path))
    assert image.get_size() == (1920, 1080)
    # Bottom corners are clear of pieces and text: the stock area's background, then the workspace's.
    r, g, b, _ = image.get_at(renderer.px(5.0, 490.0))
    assert r > b + 30 and r > g + 30
    r, g, b, _ = image.get_at(renderer.px(880.0, 490.0))
    assert b > r + 30 and b > g + 20


def test_completed_cells_are_black_and_white_open_cells_shaded(game: BlockCopyGame) -> None:
    renderer = Renderer(game.layout, (960, 540))
    state = game.state_message(0)
    surface = renderer.render(state)
    cells = [o for o in state.objects if o.kind == "cell"]
    for obj in cells:
        # Sample a block's darkest point: 0.1 in from the top-left corner is black for every type at
        # orientation 0; rotate that probe with the block so it stays on the black region.
        u, v = [(0.1, 0.1), (0.9, 0.1), (0.9, 0.9), (0.1, 0.9)][obj.orientation]
        x_mm = obj.x_mm + (u - 0.5) * obj.size_mm
        y_mm = obj.y_mm + (v - 0.5) * obj.size_mm
        value = surface.get_at(renderer.px(x_mm, y_mm))[0]
        assert value == (0 if obj.complete else 150), obj


def test_highlight_and_held_piece_are_drawn(game: BlockCopyGame) -> None:
    renderer = Renderer(game.layout, (960, 540))
    state = holding_state(game)
    assert state.held is not None
    cell = next(o for o in state.objects if o.id == "cell/0")
    with_highlight = renderer.render(state)
    edge = renderer.px(cell.x_mm, cell.y_mm - cell.size_mm * 0.56)
    assert with_highlight.get_at(edge)[:3] == (255, 150, 0)
    plain = renderer.render(msgspec.structs.replace(state, highlight_id=None, held=None))
    assert plain.get_at(edge)[:3] != (255, 150, 0)
    # The held piece at the tip changes pixels there.
    tip_area = pygame.Rect(*renderer.px(500.0 - 20.0, 60.0 - 20.0), 20, 20)
    assert any(with_highlight.get_at(p) != plain.get_at(p) for p in _points(tip_area))


def test_window_opens_shows_and_closes_twice(game: BlockCopyGame) -> None:
    renderer = Renderer(game.layout, (640, 360))
    with GameWindow((640, 360)) as window:
        window.show(renderer, game.state_message(0))
        assert window.surface.get_size() == (640, 360)
        assert not window.quit_requested()
        window.close()
    window.close()


def _points(rect: pygame.Rect) -> list[tuple[int, int]]:
    return [(x, y) for x in range(rect.left, rect.right, 2) for y in range(rect.top, rect.bottom, 2)]
