"""Gaze points as our ``ScreenGaze``: on the table (``fusion/gaze``) and on the instruction screen.

A sample without gaze (NaN in the file: blink, lost track, the gaze on the other surface) is kept,
as our own recordings keep it: ``valid`` false and no point. ``on_screen`` says the point lies
inside the plane's extent (for the table: on the Lego plate).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from devices.gaipat.frame import PlaneFrame
from devices.gaipat.records import GazeSample
from runtime.messages import ScreenGaze


def gaze_messages(
    samples: Iterable[GazeSample], frame: PlaneFrame, clock: Callable[[int], int]
) -> list[ScreenGaze]:
    """One message per sample, ``seq`` from 0; ``source_seq`` is the same (the row's index)."""
    out = []
    for seq, s in enumerate(samples):
        t_ns = clock(s.t_ms)
        if s.x is None or s.y is None:
            out.append(
                ScreenGaze(
                    t_ns=t_ns, seq=seq, x_mm=None, y_mm=None, valid=False, on_screen=False, source_seq=seq
                )
            )
            continue
        x_mm, y_mm = frame.to_mm(s.x, s.y)
        out.append(
            ScreenGaze(
                t_ns=t_ns,
                seq=seq,
                x_mm=x_mm,
                y_mm=y_mm,
                valid=True,
                on_screen=frame.contains(x_mm, y_mm),
                source_seq=seq,
            )
        )
    return out
