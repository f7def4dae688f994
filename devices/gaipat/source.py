"""Reading one figure folder's files into records, with every skipped row as a fault."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, TypeVar

from devices.gaipat.layout import FigureDir, Setup
from devices.gaipat.records import GazeSample, TableEvent, TableState
from devices.gaipat.tables import Fault, Table, read_table


class Timed(Protocol):
    @property
    def t_ms(self) -> int: ...


R = TypeVar("R", bound=Timed)


def drop_backwards(table: Table[R]) -> Table[R]:
    """Rows whose timestamp is before the previous row's become faults (equal times are kept)."""
    kept: list[tuple[int, R]] = []
    for line, record in table.rows:
        if kept and record.t_ms < kept[-1][1].t_ms:
            reason = f"timestamp {record.t_ms} is before the previous row's {kept[-1][1].t_ms}"
            table.faults.append(Fault(table.path, line, reason))
        else:
            kept.append((line, record))
    table.rows = kept
    return table


@dataclass
class FigureData:
    """What one figure folder holds, read."""

    events: Table[TableEvent]
    table_gaze: Table[GazeSample]
    states: Table[TableState]
    screen_gaze: Table[GazeSample]
    faults: list[Fault] = field(default_factory=list)

    def __post_init__(self) -> None:
        for t in (self.events, self.table_gaze, self.states, self.screen_gaze):
            self.faults += t.faults

    @property
    def epoch_ms(self) -> int | None:
        """The earliest timestamp of any file."""
        firsts = [
            t.rows[0][1].t_ms for t in (self.events, self.states, self.table_gaze, self.screen_gaze) if t.rows
        ]
        return min(firsts) if firsts else None


def read_figure(fig: FigureDir, setup: Setup) -> FigureData:
    block_cols = [f"{b}_{c}" for b in sorted(setup.blocks) for c in ("x0", "level", "holding|held")]
    return FigureData(
        events=drop_backwards(
            read_table(fig.table("events.csv"), ["timestamp", "event", "block_id|block"], TableEvent.from_row)
        ),
        table_gaze=drop_backwards(
            read_table(fig.table("gazepoints.csv"), ["timestamp", "x", "y"], GazeSample.from_row)
        ),
        states=drop_backwards(
            read_table(
                fig.table("states.csv"), ["timestamp", *block_cols], TableState.parser(sorted(setup.blocks))
            )
        ),
        screen_gaze=drop_backwards(
            read_table(fig.screen("gazepoints.csv"), ["timestamp", "x", "y"], GazeSample.from_row)
        ),
    )
