"""The simulated participant's true gaze and tip, rebuilt from the segments it publishes.

Each segment is a movement from ``from_mm`` at ``start_ns`` to ``to_mm`` at ``end_ns``, then rest at
``to_mm`` until the next segment starts. Both tracks use a minimum-jerk profile: for the hand it is
the classic model of point-to-point reaching (Flash & Hogan 1985); for saccades it gives a smooth
bell-shaped velocity whose peak, 1.875 × amplitude / duration, follows the main sequence when the
durations do (the participant draws them from it, see ``docs/participant-model.md``).

Segments may arrive in any order; they are kept sorted by start. A segment that starts at the same
time as an earlier one replaces it. Old segments are pruned once queries have moved more than
``keep_ns`` past them, so a long session costs O(1) amortised per query.
"""

from __future__ import annotations

import bisect
from typing import Generic, TypeVar

import numpy as np
from numpy.typing import NDArray

from runtime.messages import GazeSegment, TipSegment, Vec2, Vec3

S = TypeVar("S", GazeSegment, TipSegment)

#: Queries may go back this far behind the newest one (devices sample slightly out of order).
DEFAULT_KEEP_NS = 2_000_000_000
_PRUNE_BATCH = 64


def min_jerk(s: float) -> float:
    """The minimum-jerk position profile: 0 at ``s <= 0``, 1 at ``s >= 1``, smooth in between."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


#: Where the gaze is before any segment: the centre of the default 40-inch screen.
GAZE_REST_MM: Vec2 = (442.8, 249.0)
#: Where the tip is before any segment: low in front of the default screen, 250 mm away from it.
TIP_REST_MM: Vec3 = (442.8, 400.0, 250.0)


class _Track(Generic[S]):
    def __init__(self, rest: tuple[float, ...], keep_ns: int) -> None:
        self._floor = rest  # where a pruned (or absent) history leaves the point
        self._starts: list[int] = []
        self._segments: list[S] = []
        self._keep_ns = keep_ns
        self._newest_query_ns: int | None = None

    def add(self, segment: S) -> None:
        """Add one segment (any order of arrival)."""
        i = bisect.bisect_left(self._starts, segment.start_ns)
        if i < len(self._starts) and self._starts[i] == segment.start_ns:
            self._segments[i] = segment
            return
        self._starts.insert(i, segment.start_ns)
        self._segments.insert(i, segment)

    def __len__(self) -> int:
        return len(self._segments)

    @property
    def last(self) -> S | None:
        """The segment that starts last."""
        return self._segments[-1] if self._segments else None

    def settled_ns(self, t_ns: int) -> int | None:
        """Since when the point has been where it is at ``t_ns``: the end of the movement under
        way or last finished by then (``t_ns`` itself while it moves); None before any segment."""
        i = bisect.bisect_right(self._starts, t_ns) - 1
        return None if i < 0 else min(self._segments[i].end_ns, t_ns)

    def _value(self, t_ns: int) -> tuple[float, ...]:
        if self._newest_query_ns is None or t_ns > self._newest_query_ns:
            self._newest_query_ns = t_ns
            self._prune(t_ns - self._keep_ns)
        i = bisect.bisect_right(self._starts, t_ns) - 1
        if i < 0:
            return self._floor
        seg = self._segments[i]
        if t_ns >= seg.end_ns:
            return tuple(seg.to_mm)
        s = min_jerk((t_ns - seg.start_ns) / (seg.end_ns - seg.start_ns))
        return tuple(a + (b - a) * s for a, b in zip(seg.from_mm, seg.to_mm, strict=True))

    def _values(self, t_ns: NDArray[np.int64]) -> NDArray[np.float64]:
        """:meth:`_value` at each of ``t_ns`` (rows), with the same arithmetic, so equal to it."""
        t = np.asarray(t_ns, dtype=np.int64)
        if t.size and (self._newest_query_ns is None or int(t.max()) > self._newest_query_ns):
            self._newest_query_ns = int(t.max())
            self._prune(self._newest_query_ns - self._keep_ns)
        out = np.empty((t.size, len(self._floor)))
        out[:] = self._floor
        if not self._segments:
            return out
        starts = np.asarray(self._starts, dtype=np.int64)
        i = np.searchsorted(starts, t, side="right") - 1
        has = i >= 0
        ends = np.array([s.end_ns for s in self._segments], dtype=np.int64)
        a = np.array([s.from_mm for s in self._segments], dtype=np.float64)
        b = np.array([s.to_mm for s in self._segments], dtype=np.float64)
        k = i[has]
        start_k, end_k = starts[k], ends[k]
        tk = t[has]
        moving = tk < end_k
        s = np.ones(tk.size)
        x = (tk[moving] - start_k[moving]) / (end_k[moving] - start_k[moving])
        x = np.clip(x, 0.0, 1.0)
        s[moving] = x * x * x * (10.0 + x * (-15.0 + 6.0 * x))
        value = a[k] + (b[k] - a[k]) * s[:, None]
        value[~moving] = b[k][~moving]  # at rest: exactly the end point, as the scalar path
        out[has] = value
        return out

    def _prune(self, before_ns: int) -> None:
        # Keep the segment active at ``before_ns``; drop everything before it, in batches.
        i = bisect.bisect_right(self._starts, before_ns) - 1
        if i >= _PRUNE_BATCH:
            self._floor = tuple(self._segments[i - 1].to_mm)
            del self._starts[:i]
            del self._segments[:i]


class GazeTrack(_Track[GazeSegment]):
    """The true gaze point on the screen (mm) over time."""

    def __init__(self, rest_mm: Vec2 = GAZE_REST_MM, keep_ns: int = DEFAULT_KEEP_NS) -> None:
        super().__init__(rest_mm, keep_ns)

    def at(self, t_ns: int) -> Vec2:
        """The gaze point (x_mm, y_mm) at ``t_ns``."""
        x, y = self._value(t_ns)
        return (x, y)

    def at_many(self, t_ns: NDArray[np.int64]) -> NDArray[np.float64]:
        """The gaze points at each of ``t_ns``, shape ``(n, 2)``; equal to :meth:`at` row by row."""
        return self._values(t_ns)


class TipTrack(_Track[TipSegment]):
    """The true robot tip (screen mm, z in front of the screen) over time."""

    def __init__(self, rest_mm: Vec3 = TIP_REST_MM, keep_ns: int = DEFAULT_KEEP_NS) -> None:
        super().__init__(rest_mm, keep_ns)

    def at(self, t_ns: int) -> Vec3:
        """The tip (x_mm, y_mm, z_mm) at ``t_ns``."""
        x, y, z = self._value(t_ns)
        return (x, y, z)

    def at_many(self, t_ns: NDArray[np.int64]) -> NDArray[np.float64]:
        """The tip at each of ``t_ns``, shape ``(n, 3)``; equal to :meth:`at` row by row."""
        return self._values(t_ns)
