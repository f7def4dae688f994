"""Draws the block-copy game with pygame, from a :class:`~runtime.messages.GameState` alone.

Because it reads only the published state (plus the screen layout), it renders live games and
replays alike. It works offscreen (``SDL_VIDEODRIVER=dummy``) on a plain :class:`pygame.Surface`,
and in a window through :class:`GameWindow`. Nothing here initialises pygame at import time.
"""

from __future__ import annotations

import os
from pathlib import Path
from types import TracebackType

import pygame

from game.blocks import black_polygon
from game.layout import Layout, RectMM
from runtime.messages import GameObject, GameState

Color = tuple[int, int, int]

STOCK_TINT: Color = (236, 186, 186)
WORKSPACE_TINT: Color = (186, 200, 238)
BLACK: Color = (0, 0, 0)
WHITE: Color = (255, 255, 255)
SHADE_DARK: Color = (150, 150, 150)
SHADE_LIGHT: Color = (228, 228, 228)
OUTLINE: Color = (90, 90, 90)
HIGHLIGHT: Color = (255, 150, 0)
TIP: Color = (20, 150, 40)
JAW: Color = (60, 60, 70)
TEXT: Color = (20, 20, 20)

DEFAULT_SIZE_PX = (1920, 1080)


class Renderer:
    """Draws game states onto surfaces of ``size_px`` pixels showing the whole screen of ``layout``."""

    def __init__(self, layout: Layout, size_px: tuple[int, int] = DEFAULT_SIZE_PX) -> None:
        self.layout = layout
        self.size_px = size_px
        self.scale_x = size_px[0] / layout.screen_width_mm
        self.scale_y = size_px[1] / layout.screen_height_mm
        self._font: pygame.font.Font | None = None

    def px(self, x_mm: float, y_mm: float) -> tuple[int, int]:
        """The pixel of a point in screen mm."""
        return round(x_mm * self.scale_x), round(y_mm * self.scale_y)

    def render(self, state: GameState) -> pygame.Surface:
        """A new surface of ``size_px`` showing ``state``."""
        surface = pygame.Surface(self.size_px)
        self.draw(surface, state)
        return surface

    def draw(self, surface: pygame.Surface, state: GameState) -> None:
        """Draw ``state`` over the whole of ``surface`` (which must be ``size_px``)."""
        surface.fill(self._rgb(WORKSPACE_TINT), self._rect(self.layout.workspace))
        surface.fill(self._rgb(STOCK_TINT), self._rect(self.layout.stock_area))
        for obj in state.objects:
            if obj.kind == "cell":
                self._draw_block(surface, obj, shaded=not obj.complete)
            elif obj.present:
                self._draw_block(surface, obj, shaded=False)
        self._draw_highlight(surface, state)
        self._draw_tool(surface, state)
        self._draw_status(surface, state)

    # --- pieces -------------------------------------------------------------------------------

    def _draw_block(self, surface: pygame.Surface, obj: GameObject, shaded: bool) -> None:
        self._draw_piece(surface, obj.block_type, obj.orientation, obj.x_mm, obj.y_mm, obj.size_mm, shaded)

    def _draw_piece(
        self,
        surface: pygame.Surface,
        block_type: int,
        orientation: int,
        x_mm: float,
        y_mm: float,
        size_mm: float,
        shaded: bool,
    ) -> None:
        rect = self._square(x_mm, y_mm, size_mm)
        dark, light = (SHADE_DARK, SHADE_LIGHT) if shaded else (BLACK, WHITE)
        pygame.draw.rect(surface, light, rect)
        points = [
            (rect.x + u * rect.width, rect.y + v * rect.height)
            for u, v in black_polygon(block_type, orientation)
        ]
        pygame.draw.polygon(surface, dark, points)
        pygame.draw.rect(surface, OUTLINE, rect, width=max(1, rect.width // 40))

    def _draw_highlight(self, surface: pygame.Surface, state: GameState) -> None:
        if state.highlight_id is None:
            return
        for obj in state.objects:
            if obj.id == state.highlight_id:
                rect = self._square(obj.x_mm, obj.y_mm, obj.size_mm * 1.18)
                pygame.draw.rect(surface, HIGHLIGHT, rect, width=max(3, rect.width // 18))

    # --- tip, gripper, held piece ---------------------------------------------------------------

    def _draw_tool(self, surface: pygame.Surface, state: GameState) -> None:
        if state.tip_x_mm is None or state.tip_y_mm is None:
            return
        x_mm, y_mm = state.tip_x_mm, state.tip_y_mm
        size_mm = self.layout.piece_mm
        if state.held is not None:
            self._draw_piece(
                surface, state.held.block_type, state.held.orientation, x_mm, y_mm, size_mm * 0.9, False
            )
        self._draw_jaws(surface, x_mm, y_mm, size_mm, _closure(state))
        centre = self.px(x_mm, y_mm)
        radius = max(4, round(size_mm * 0.12 * self.scale_x))
        pygame.draw.circle(surface, TIP, centre, radius, width=max(2, radius // 3))
        arm = radius * 2
        pygame.draw.line(surface, TIP, (centre[0] - arm, centre[1]), (centre[0] + arm, centre[1]), 2)
        pygame.draw.line(surface, TIP, (centre[0], centre[1] - arm), (centre[0], centre[1] + arm), 2)

    def _draw_jaws(
        self, surface: pygame.Surface, x_mm: float, y_mm: float, size_mm: float, closure: float
    ) -> None:
        """Two jaws beside the tip: 1.5 piece widths apart when open, gripping the piece when closed."""
        half_gap_mm = size_mm * (0.75 - 0.27 * closure)
        jaw_w_mm, jaw_h_mm = size_mm * 0.12, size_mm * 1.1
        for side in (-1, 1):
            cx_mm = x_mm + side * (half_gap_mm + jaw_w_mm / 2)
            rect = self._rect(RectMM(cx_mm - jaw_w_mm / 2, y_mm - jaw_h_mm / 2, jaw_w_mm, jaw_h_mm))
            pygame.draw.rect(surface, JAW, rect)

    # --- text ---------------------------------------------------------------------------------

    def _draw_status(self, surface: pygame.Surface, state: GameState) -> None:
        if self._font is None:
            pygame.font.init()
            self._font = pygame.font.Font(None, max(12, self.size_px[1] // 30))
        status = "running" if state.running else "paused" if state.paused else "stopped"
        text = f"trial {state.trial}   placed {state.placed}/{state.to_place}   {status}"
        image = self._font.render(text, True, TEXT)
        surface.blit(image, (self.size_px[1] // 90, self.size_px[1] // 90))

    # --- geometry -----------------------------------------------------------------------------

    def _rect(self, rect: RectMM) -> pygame.Rect:
        left, top = self.px(rect.x_mm, rect.y_mm)
        right, bottom = self.px(rect.x_mm + rect.width_mm, rect.y_mm + rect.height_mm)
        return pygame.Rect(left, top, right - left, bottom - top)

    def _square(self, x_mm: float, y_mm: float, size_mm: float) -> pygame.Rect:
        return self._rect(RectMM(x_mm - size_mm / 2, y_mm - size_mm / 2, size_mm, size_mm))

    @staticmethod
    def _rgb(color: Color) -> pygame.Color:
        return pygame.Color(*color)


def _closure(state: GameState) -> float:
    """How far the jaws are closed, 0 (open) to 1 (closed)."""
    progress = min(1.0, max(0.0, state.gripper_progress))
    return {"open": 0.0, "closing": progress, "closed": 1.0, "opening": 1.0 - progress}[state.gripper]


def save_png(surface: pygame.Surface, path: str | os.PathLike[str]) -> Path:
    """Write ``surface`` as a PNG file at ``path`` (parent folders created); returns the path."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    pygame.image.save(surface, str(target))
    return target


class GameWindow:
    """A pygame window showing rendered frames; a context manager, and closing twice is harmless.

    Needs a display (or ``SDL_VIDEODRIVER=dummy``, in which case nothing is visible).
    """

    def __init__(
        self, size_px: tuple[int, int] = DEFAULT_SIZE_PX, title: str = "block copy", fullscreen: bool = False
    ):
        self.size_px = size_px
        self.title = title
        self.fullscreen = fullscreen
        self._screen: pygame.Surface | None = None

    def __enter__(self) -> GameWindow:
        self.open()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def open(self) -> pygame.Surface:
        """Open the window (once) and return its surface."""
        if self._screen is None:
            pygame.display.init()
            flags = pygame.FULLSCREEN if self.fullscreen else 0
            self._screen = pygame.display.set_mode(self.size_px, flags)
            pygame.display.set_caption(self.title)
        return self._screen

    @property
    def surface(self) -> pygame.Surface:
        return self.open()

    def show(self, renderer: Renderer, state: GameState) -> None:
        """Draw ``state`` into the window and flip it."""
        renderer.draw(self.surface, state)
        pygame.display.flip()

    def quit_requested(self) -> bool:
        """Pump the window's events; true if the user closed it or pressed Escape."""
        return any(is_quit(event) for event in self.pump())

    def pump(self) -> list[pygame.event.Event]:
        """The window's events since the last pump (none before it is open)."""
        return pygame.event.get() if self._screen is not None else []

    def close(self) -> None:
        if self._screen is not None:
            self._screen = None
            pygame.display.quit()


def is_quit(event: pygame.event.Event) -> bool:
    return event.type == pygame.QUIT or (event.type == pygame.KEYDOWN and event.key == pygame.K_ESCAPE)
