"""Writing one figure of one participant as one of our MCAP recordings."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from devices.gaipat.clock import FigureClock
from devices.gaipat.frame import SCREEN
from devices.gaipat.game import EventConverter, StateConverter, StateLookup, convert_events
from devices.gaipat.gaze import gaze_messages
from devices.gaipat.layout import FigureDir, Setup
from devices.gaipat.records import TableEvent
from devices.gaipat.source import FigureData
from devices.gaipat.tables import Fault
from devices.gaipat.world import PLACE_TOLERANCE_MM, Figure
from runtime.keys import FUSION_GAZE, GAME_EVENTS, GAME_STATE, SCREEN_GAZE, SessionKeys
from runtime.messages import GameEvent, Message
from runtime.recording import RecordingWriter, SessionMetadata

TRACKERS = {"remote": ("Fovio FX3", "Tobii 4C"), "head_mounted": ("Pupil Labs Core", "Pupil Labs Core")}


def session_id(participant: str) -> str:
    return f"gaipat-{participant}"


def recording_path(out: Path, participant: str, index: int, figure: str) -> Path:
    """``<out>/<participant>/<NN>-<figure>.mcap``, NN the figure's index (its order in the study)."""
    return out / participant / f"{index:02d}-{figure}.mcap"


@dataclass(frozen=True)
class ImportedFigure:
    """One written recording and what went into it."""

    participant: str
    figure: str
    path: Path
    messages: dict[str, int]
    events: dict[str, int]
    gaze_without_data: dict[str, int]


def metadata(fig: FigureDir, setup: Setup, figure: Figure, clock: FigureClock) -> SessionMetadata:
    info = setup.participants.get(fig.participant)
    kind = info.setup if info else "unknown"
    table_tracker, screen_tracker = TRACKERS.get(kind, ("unknown", "unknown"))
    steps = [{"step": c.step, "block": c.block, "cell": c.id, "level": c.level} for c in figure.cells]
    extra = {
        "dataset": str(setup.root.resolve()),
        "license": "LGPL-2.1",
        "figure": fig.figure,
        "setup": kind,
        "posture": info.position if info else "unknown",
        "tracker": table_tracker,
        "screen_tracker": screen_tracker,
        "table_width_mm": f"{figure.frame.width_mm:g}",
        "table_height_mm": f"{figure.frame.height_mm:g}",
        "screen_width_mm": f"{SCREEN.width_mm:g}",
        "screen_height_mm": f"{SCREEN.height_mm:g}",
        "place_tolerance_mm": f"{PLACE_TOLERANCE_MM:g}",
        "steps": json.dumps(steps),
    }
    if info:
        extra.update({f"calibration_{k}": v for k, v in info.calibration.items()})
    return SessionMetadata(
        study="gaipat",
        source="gaipat",
        participant=fig.participant,
        session=session_id(fig.participant),
        trial=figure.index,
        trial_name=fig.figure,
        seed=0,
        practice=False,
        time_scale=1.0,
        epoch_ns=clock.epoch_ns,
        extra=extra,
    )


def _events(
    fig: FigureDir, data: FigureData, conv: EventConverter, epoch_ms: int
) -> tuple[list[GameEvent], list[Fault]]:
    path = fig.table("events.csv")
    rows = list(data.events.rows)
    faults = []
    if not any(ev.kind == "start" for _, ev in rows):
        reason = "no start event: trial_start written at the first sample"
        faults.append(Fault(path, 0, reason, kind="repaired"))
        rows.insert(0, (0, TableEvent(epoch_ms, "start", None)))
    if not any(ev.kind == "end" for _, ev in rows):
        faults.append(Fault(path, 0, "no end event: no trial_complete"))
    events, skipped = convert_events(rows, conv, lambda line, reason: Fault(path, line, reason))
    return events, faults + skipped


def write_figure(
    fig: FigureDir, setup: Setup, data: FigureData, figure: Figure, out: Path
) -> tuple[ImportedFigure, list[Fault]]:
    """Convert and write; the file appears under its name only once complete."""
    assert data.epoch_ms is not None
    clock = FigureClock(data.epoch_ms)
    keys = SessionKeys(session_id(fig.participant))
    state_conv = StateConverter(figure, clock)
    states = data.states.records
    events, faults = _events(fig, data, EventConverter(figure, clock, StateLookup(states)), clock.epoch_ms)
    streams: list[tuple[str, Sequence[Message]]] = [
        (keys.data(*GAME_EVENTS), events),
        (keys.data(*GAME_STATE), [state_conv.convert(s) for s in states]),
        (keys.data(*FUSION_GAZE), gaze_messages(data.table_gaze.records, figure.frame, clock)),
        (keys.data(*SCREEN_GAZE), gaze_messages(data.screen_gaze.records, SCREEN, clock)),
    ]
    merged = sorted(
        ((m.t_ns, order, key, m) for order, (key, msgs) in enumerate(streams) for m in msgs),
        key=lambda item: (item[0], item[1]),
    )
    path = recording_path(out, fig.participant, figure.index, fig.figure)
    partial = path.with_name(path.name + ".partial")
    with RecordingWriter(partial, metadata(fig, setup, figure, clock)) as writer:
        for t_ns, _, key, msg in merged:
            writer.write(key, msg, t_ns)
    partial.replace(path)
    kinds: dict[str, int] = {}
    for ev in events:
        kinds[ev.kind] = kinds.get(ev.kind, 0) + 1
    no_gaze = {
        "table": sum(1 for s in data.table_gaze.records if s.x is None),
        "screen": sum(1 for s in data.screen_gaze.records if s.x is None),
    }
    counts = {key.split("/", 2)[2]: len(msgs) for key, msgs in streams}
    return ImportedFigure(fig.participant, fig.figure, path, counts, kinds, no_gaze), faults
