"""Where the game role's frames go: a pygame window paced in real time, or only screenshots.

Rendering is paced by the real-time clock, not by the session clock: at ``time_scale`` 20 the game
state changes far faster than anyone can watch, and drawing every state would waste the CPU.
Offscreen, nothing is drawn until a screenshot is asked for (a 1920 x 1080 frame costs about 4 ms).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from types import TracebackType
from typing import Literal

import pygame

from game.errors import GameError
from game.render import GameWindow, Renderer, is_quit, save_png
from runtime.messages import GameState

DisplayMode = Literal["window", "offscreen"]
DISPLAY_CHOICES = ("auto", "window", "offscreen")


def resolve_display(choice: str, environ: Mapping[str, str]) -> DisplayMode:
    """``auto`` → a window when ``environ`` names a display (X11 or Wayland), else offscreen."""
    if choice == "auto":
        return "window" if environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY") else "offscreen"
    if choice == "window":
        return "window"
    if choice == "offscreen":
        return "offscreen"
    raise GameError(f"display: {choice!r}, expected one of {', '.join(DISPLAY_CHOICES)}")


def screenshot_path(base: str | os.PathLike[str], trial: int | None) -> Path:
    """``shots/game.png`` → ``shots/game-trial02.png`` for trial 2, the path itself for ``None``."""
    path = Path(base)
    if trial is None:
        return path
    return path.with_name(f"{path.stem}-trial{trial:02d}{path.suffix or '.png'}")


class Display:
    """Shows offered game states at most ``fps`` times per real second; a context manager.

    ``offscreen`` sets ``SDL_VIDEODRIVER=dummy`` before pygame opens anything and draws only for
    :meth:`screenshot`. Closing twice is harmless.
    """

    def __init__(
        self,
        mode: DisplayMode,
        renderer: Renderer,
        fps: float,
        now_s: Callable[[], float] = time.monotonic,
    ) -> None:
        self.mode = mode
        self.renderer = renderer
        self.frames = 0
        self.last_state: GameState | None = None
        self._period_s = 1.0 / fps
        self._now_s = now_s
        self._next_frame_s = 0.0
        self._window: GameWindow | None = None
        self._quit = False
        #: Called with the window's events after each drawn frame (manual play's pointer).
        self.on_events: Callable[[list[pygame.event.Event]], object] | None = None

    def __enter__(self) -> Display:
        self.open()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def open(self) -> None:
        if self.mode == "offscreen":
            os.environ["SDL_VIDEODRIVER"] = "dummy"
        elif self._window is None:
            self._window = GameWindow(self.renderer.size_px)
            self._window.open()

    def offer(self, state: GameState) -> None:
        """Remember ``state``; in a window, draw it if a frame is due and pump the window's events."""
        self.last_state = state
        if self._window is None:
            return
        now_s = self._now_s()
        if now_s < self._next_frame_s:
            return
        # After a stall, resume at the nominal rate rather than drawing the missed frames.
        self._next_frame_s = max(self._next_frame_s + self._period_s, now_s)
        self._window.show(self.renderer, state)
        self.frames += 1
        events = self._window.pump()
        if any(is_quit(event) for event in events):
            self._quit = True
        if self.on_events is not None:
            self.on_events(events)

    @property
    def quit_requested(self) -> bool:
        """The window was closed or Escape pressed (never offscreen)."""
        return self._quit

    def screenshot(self, path: str | os.PathLike[str]) -> Path | None:
        """Draw the last offered state and write it as a PNG; ``None`` if nothing was offered yet."""
        state = self.last_state
        if state is None:
            return None
        if self._window is None:
            return save_png(self.renderer.render(state), path)
        self._window.show(self.renderer, state)
        return save_png(self._window.surface, path)

    def close(self) -> None:
        if self._window is not None:
            self._window.close()
            self._window = None
        pygame.quit()
