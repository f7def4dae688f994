"""Reading one figure folder's files into records, with every skipped row and every repair as a fault.

Each file's rows are put in time order by dropping the fewest rows (:mod:`devices.gaipat.order`).
The events' ``start`` is left out of that: it is judged against the whole figure instead, so that
a start stamped after the first grasps costs the start, never the grasps (:func:`start_from_data`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from devices.gaipat.layout import FigureDir, Setup
from devices.gaipat.order import drop_time_outliers, first_ms
from devices.gaipat.records import GazeSample, TableEvent, TableState
from devices.gaipat.tables import Fault, Table, read_table


def read_events(path: Path) -> Table[TableEvent]:
    """The events in time order, the first ``start`` first whatever its time (see :func:`start_from_data`)."""
    table = read_table(path, ["timestamp", "event", "block_id|block"], TableEvent.from_row)
    start = next((row for row in table.rows if row[1].kind == "start"), None)
    table.rows = [row for row in table.rows if row is not start]
    drop_time_outliers(table)
    if start is not None:
        table.rows.insert(0, start)
    return table


def _name(path: Path) -> str:
    return f"{path.parent.name}/{path.name}"


def start_from_data(events: Table[TableEvent], others: list[Table[GazeSample] | Table[TableState]]) -> None:
    """A ``start`` after the figure's first event or first sample is moved to the first sample.

    That repair is a fault of kind ``repaired`` on the start's line. ``events`` comes from
    :func:`read_events`; every table is in time order.
    """
    if not events.rows or events.rows[0][1].kind != "start":
        return
    line, start = events.rows[0]
    first_event = events.rows[1] if len(events.rows) > 1 else None
    firsts = [(t.rows[0][1].t_ms, t.path) for t in others if t.rows]
    if first_event is not None:
        firsts.append((first_event[1].t_ms, events.path))
    if not firsts or start.t_ms <= min(firsts)[0]:
        return
    epoch_ms, epoch_path = min(firsts)
    if first_event is not None and first_event[1].t_ms < start.t_ms:
        evidence = f"first {first_event[1].kind} at {first_event[1].t_ms} ms, line {first_event[0]}"
    else:
        evidence = f"{_name(epoch_path)} starts at {epoch_ms} ms"
    events.rows[0] = (line, TableEvent(epoch_ms, "start", None))
    done = f"trial_start written at the figure's first sample, {epoch_ms} ms ({_name(epoch_path)})"
    reason = f"start row at {start.t_ms} ms contradicts the data ({evidence}): {done}"
    events.faults.append(Fault(events.path, line, reason, kind="repaired"))


@dataclass
class FigureData:
    """What one figure folder holds, read: every table in time order."""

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
        """The earliest timestamp of any file: of the rows kept, so never a dropped outlier's."""
        firsts = [
            first_ms(self.events),
            first_ms(self.states),
            first_ms(self.table_gaze),
            first_ms(self.screen_gaze),
        ]
        kept = [t for t in firsts if t is not None]
        return min(kept) if kept else None


def read_figure(fig: FigureDir, setup: Setup) -> FigureData:
    block_cols = [f"{b}_{c}" for b in sorted(setup.blocks) for c in ("x0", "level", "holding|held")]
    events = read_events(fig.table("events.csv"))
    table_gaze = drop_time_outliers(
        read_table(fig.table("gazepoints.csv"), ["timestamp", "x", "y"], GazeSample.from_row)
    )
    parse_state = TableState.parser(sorted(setup.blocks))
    states = drop_time_outliers(read_table(fig.table("states.csv"), ["timestamp", *block_cols], parse_state))
    screen_gaze = drop_time_outliers(
        read_table(fig.screen("gazepoints.csv"), ["timestamp", "x", "y"], GazeSample.from_row)
    )
    start_from_data(events, [table_gaze, states, screen_gaze])
    return FigureData(events=events, table_gaze=table_gaze, states=states, screen_gaze=screen_gaze)
