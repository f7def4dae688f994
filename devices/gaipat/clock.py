"""The recording's clock: session ns from the dataset's Unix milliseconds.

``t_ns = (t_ms - epoch_ms) * 1_000_000`` with ``epoch_ms`` the earliest timestamp among the rows
kept of the figure's files (``FigureData.epoch_ms``: never a row dropped out of time order; its
``start`` event in every figure of the dataset): each recording starts at 0,
as one of our trials does. ``epoch_ns`` in the metadata is ``epoch_ms`` as Unix ns, so absolute
times can be recovered. Table and screen files share that clock (their ``start`` and ``end``
events are identical, README).
"""

from __future__ import annotations

from dataclasses import dataclass

NS_PER_MS = 1_000_000


@dataclass(frozen=True)
class FigureClock:
    epoch_ms: int

    def __call__(self, t_ms: int) -> int:
        return (t_ms - self.epoch_ms) * NS_PER_MS

    @property
    def epoch_ns(self) -> int:
        return self.epoch_ms * NS_PER_MS
