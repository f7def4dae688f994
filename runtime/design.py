"""A within-participant study design: each participant's order of the conditions.

A balanced Latin square (Williams' design) puts every condition in every position equally often
and follows every condition by every other one equally often, so that neither practice nor
carry-over from the previous condition favours one policy. For an odd number of conditions the
square needs twice as many rows (each row and its mirror image).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeVar

T = TypeVar("T")


def balanced_latin_square(n: int) -> list[list[int]]:
    """The rows of a balanced Latin square over ``n`` conditions (``n`` rows, ``2n`` if odd)."""
    if n < 1:
        raise ValueError(f"a Latin square needs at least one condition, got {n}")
    first, low, high = [0], 1, n - 1
    while len(first) < n:
        first.append(low)
        low += 1
        if len(first) < n:
            first.append(high)
            high -= 1
    rows = [[(c + r) % n for c in first] for r in range(n)]
    if n % 2:
        rows += [row[::-1] for row in rows]
    return rows


def condition_order(conditions: Sequence[T], participant_index: int, latin_square: bool = True) -> list[T]:
    """The order in which participant number ``participant_index`` (from 0) plays ``conditions``."""
    if not latin_square:
        return list(conditions)
    rows = balanced_latin_square(len(conditions))
    return [conditions[i] for i in rows[participant_index % len(rows)]]
