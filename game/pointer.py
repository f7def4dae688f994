"""The game window's pointer, buttons and keys as samples, for manual play (``game/pointer``)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import pygame

from runtime.messages import PointerSample


def pointer_sample_from_pygame(
    t_ns: int,
    pos_px: tuple[int, int] | None,
    buttons: int,
    held_keys: Iterable[str],
    px_per_mm: tuple[float, float],
) -> PointerSample:
    """A pointer sample from the window's state: pointer in pixels (``None``: outside), buttons
    as bits, key names held, and the renderer's scale."""
    if pos_px is None:
        return PointerSample(t_ns=t_ns, x_mm=None, y_mm=None, buttons=buttons, keys=tuple(sorted(held_keys)))
    return PointerSample(
        t_ns=t_ns,
        x_mm=pos_px[0] / px_per_mm[0],
        y_mm=pos_px[1] / px_per_mm[1],
        buttons=buttons,
        keys=tuple(sorted(held_keys)),
    )


@dataclass
class PointerTracker:
    """Follows the window's pointer, buttons and keys from its pygame events.

    :meth:`feed` takes the events of one pump of the window and returns one sample per button or
    key change plus one for the frame. Losing the focus releases everything (the window gets no
    key-up then). ``px_per_mm``: the renderer's ``(scale_x, scale_y)``.
    """

    px_per_mm: tuple[float, float]
    pos_px: tuple[int, int] | None = None
    buttons: int = 0
    held_keys: set[str] = field(default_factory=set)

    def feed(self, events: Iterable[pygame.event.Event], t_ns: int) -> list[PointerSample]:
        import pygame

        samples = []
        for ev in events:
            if ev.type == pygame.MOUSEMOTION:
                self.pos_px = (int(ev.pos[0]), int(ev.pos[1]))
            elif ev.type in (pygame.MOUSEBUTTONDOWN, pygame.MOUSEBUTTONUP) and 1 <= ev.button <= 3:
                bit = 1 << (ev.button - 1)
                self.buttons = (
                    self.buttons | bit if ev.type == pygame.MOUSEBUTTONDOWN else self.buttons & ~bit
                )
                self.pos_px = (int(ev.pos[0]), int(ev.pos[1]))
                samples.append(self.sample(t_ns))
            elif ev.type in (pygame.KEYDOWN, pygame.KEYUP):
                name = pygame.key.name(ev.key)
                if ev.type == pygame.KEYDOWN:
                    self.held_keys.add(name)
                else:
                    self.held_keys.discard(name)
                samples.append(self.sample(t_ns))
            elif ev.type == pygame.WINDOWLEAVE:
                self.pos_px = None
            elif ev.type == pygame.WINDOWFOCUSLOST:
                self.buttons, self.held_keys = 0, set()
                samples.append(self.sample(t_ns))
        samples.append(self.sample(t_ns))
        return samples

    def sample(self, t_ns: int) -> PointerSample:
        return pointer_sample_from_pygame(t_ns, self.pos_px, self.buttons, self.held_keys, self.px_per_mm)
