"""Reading the dataset's CSV files row by row, keeping every fault with its file and line.

A file is read in full even when some rows are bad: a malformed row (wrong number of fields, a
value that is not a number, a NaN where a number is required) becomes a :class:`Fault` and the
rest of the file is kept. Line numbers are 1-based and count the header, so ``events.csv:3`` is
the second data row, as an editor shows it.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Generic, Literal, TypeAlias, TypeVar

from devices.gaipat.errors import RowError

T = TypeVar("T")

FaultKind: TypeAlias = Literal["skipped", "repaired"]


@dataclass(frozen=True)
class Fault:
    """Something skipped (a file, ``line`` 0, a row, a figure or a participant), or repaired.

    ``kind`` ``"repaired"``: the data were kept and something was written in place of what the file
    says (a ``start`` the data contradict); ``reason`` then says what was done.
    """

    path: Path
    line: int
    reason: str
    kind: FaultKind = "skipped"

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: {self.reason}" if self.line else f"{self.path}: {self.reason}"


@dataclass(frozen=True)
class Row:
    """One data row with its header, for typed access by column name."""

    values: list[str]
    index: dict[str, int]

    def text(self, *names: str) -> str:
        """The first of ``names`` that the header has (the README and the files differ in places)."""
        for name in names:
            i = self.index.get(name)
            if i is not None:
                return self.values[i].strip()
        raise RowError(f"no column {' or '.join(map(repr, names))}")

    def number(self, *names: str) -> float:
        """A finite number; NaN, infinities and text are row errors."""
        value = self.optional_number(*names)
        if value is None:
            raise RowError(f"{names[0]} is NaN, expected a number")
        return value

    def optional_number(self, *names: str) -> float | None:
        """A number, or ``None`` for NaN (the dataset's "no data")."""
        raw = self.text(*names)
        try:
            value = float(raw)
        except ValueError as err:
            raise RowError(f"{names[0]} = {raw!r} is not a number") from err
        if math.isnan(value):
            return None
        if math.isinf(value):
            raise RowError(f"{names[0]} = {raw!r} is not finite")
        return value

    def integer(self, *names: str) -> int:
        value = self.number(*names)
        if value != int(value):
            raise RowError(f"{names[0]} = {value!r} is not an integer")
        return int(value)


@dataclass
class Table(Generic[T]):
    """The rows of one file that parsed, with their line numbers, and the faults of the others."""

    path: Path
    rows: list[tuple[int, T]] = field(default_factory=list)
    faults: list[Fault] = field(default_factory=list)

    @property
    def records(self) -> list[T]:
        return [record for _, record in self.rows]


def read_table(path: Path, required: Iterable[str], parse: Callable[[Row], T]) -> Table[T]:
    """Parse every row of ``path`` with ``parse``; a header without ``required`` columns is a fault.

    ``required`` entries may be alternatives separated by ``|`` (``"block_id|block"``).
    """
    table: Table[T] = Table(path)
    with path.open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            table.faults.append(Fault(path, 0, "empty file (no header)"))
            return table
        index = {name.strip(): i for i, name in enumerate(header)}
        missing = [r for r in required if not any(a in index for a in r.split("|"))]
        if missing:
            table.faults.append(Fault(path, 1, f"header lacks column(s) {missing}; has {list(index)}"))
            return table
        for line, values in enumerate(reader, start=2):
            if not values:
                continue  # a blank line carries nothing
            if len(values) != len(header):
                reason = f"{len(values)} fields, the header has {len(header)}"
                table.faults.append(Fault(path, line, reason))
                continue
            try:
                table.rows.append((line, parse(Row(values, index))))
            except RowError as err:
                table.faults.append(Fault(path, line, str(err)))
    return table
