"""Rows out of time order: the fewest dropped to put a file back in order.

A file's rows should be in time order. A row that is not (a bogus timestamp far in the future or
the past, a row logged with another row's time) is an outlier: the rows kept are a longest
subsequence of the rows whose timestamps never decrease, so one bad row costs that row alone,
wherever it is and whatever its value. Equal timestamps are in order. Of several equally long
subsequences, the one keeping the earliest rows is taken: of two rows that contradict each other
alone, the later one is dropped.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from itertools import pairwise
from typing import Protocol, TypeVar

from devices.gaipat.tables import Fault, Table


class Timed(Protocol):
    @property
    def t_ms(self) -> int: ...


R = TypeVar("R", bound=Timed)


def first_ms(table: Table[R]) -> int | None:
    """The earliest timestamp of a table in time order, ``None`` if it has no rows."""
    return table.rows[0][1].t_ms if table.rows else None


def _chain_lengths(times: Sequence[int]) -> list[int]:
    """For each row, the length of the longest chain of rows in time order that starts at it.

    Patience sorting from the last row back, on negated times (a chain forward that never
    decreases is a chain backward that never increases): ``tails[k]`` is the least negated first
    time of a chain of ``k + 1`` rows seen so far. O(n log n).
    """
    lengths = [0] * len(times)
    tails: list[int] = []
    for i in range(len(times) - 1, -1, -1):
        key = -times[i]
        k = bisect.bisect_right(tails, key)
        if k == len(tails):
            tails.append(key)
        else:
            tails[k] = key
        lengths[i] = k + 1
    return lengths


def longest_in_order(times: Sequence[int]) -> list[int]:
    """Indices of a longest non-decreasing subsequence of ``times``, the earliest rows preferred.

    Going forward, each step takes the first row that is not before the last one taken and from
    which a chain long enough to finish still starts: of all the longest subsequences, the one
    whose indices are smallest, compared in order.
    """
    if all(a <= b for a, b in pairwise(times)):
        return list(range(len(times)))
    lengths = _chain_lengths(times)
    need = max(lengths)
    kept: list[int] = []
    for i, t in enumerate(times):
        if need and lengths[i] >= need and (not kept or t >= times[kept[-1]]):
            kept.append(i)
            need -= 1
    return kept


def _kept_row(rows: Sequence[tuple[int, Timed]], i: int | None, none: str) -> str:
    if i is None:
        return none
    line, record = rows[i]
    return f"{record.t_ms} (line {line})"


def drop_time_outliers(table: Table[R]) -> Table[R]:
    """Keep the longest time-ordered subsequence of rows (:func:`longest_in_order`); the others
    become faults naming the kept rows around them."""
    kept = longest_in_order([record.t_ms for _, record in table.rows])
    if len(kept) == len(table.rows):
        return table
    bounds: list[int | None] = [None, *kept, None]
    k = 0  # bounds[k] is the kept row before the current row, bounds[k + 1] the one after it
    for i, (line, record) in enumerate(table.rows):
        if k < len(kept) and kept[k] == i:
            k += 1
            continue
        before = _kept_row(table.rows, bounds[k], "none before it")
        after = _kept_row(table.rows, bounds[k + 1], "none after it")
        reason = f"timestamp {record.t_ms} is out of time order between the kept rows {before} and {after}"
        table.faults.append(Fault(table.path, line, f"{reason}: dropped"))
    table.rows = [table.rows[i] for i in kept]
    return table
