"""The dataset's rows as typed records, each with a ``from_row`` parser.

Times are the dataset's own: integer milliseconds since the Unix epoch (``t_ms``). Positions are
the dataset's relative plane coordinates: 0..1 across the surface (table or screen), origin at its
top-left corner, x to the right, y down; :mod:`devices.gaipat.frame` turns them into millimetres.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, TypeAlias, cast, get_args

from devices.gaipat.errors import RowError
from devices.gaipat.tables import Row

Vec2: TypeAlias = tuple[float, float]
Corners: TypeAlias = tuple[Vec2, Vec2, Vec2, Vec2]
TableEventKind: TypeAlias = Literal["start", "grasp", "release", "end"]
TABLE_EVENT_KINDS: tuple[str, ...] = get_args(TableEventKind)


def timestamp_ms(row: Row) -> int:
    return row.integer("timestamp")


def corners(row: Row, prefix: str, alt_prefix: str | None = None) -> Corners:
    """The four corners ``<prefix>x0, <prefix>y0 ... <prefix>x3, <prefix>y3``, top left first."""

    def coord(axis: str, k: int) -> float:
        names = [f"{prefix}{axis}{k}"] + ([f"{alt_prefix}{axis}{k}"] if alt_prefix else [])
        return row.number(*names)

    c0, c1, c2, c3 = ((coord("x", k), coord("y", k)) for k in range(4))
    return (c0, c1, c2, c3)


@dataclass(frozen=True)
class GazeSample:
    """One gaze point; ``x``, ``y`` are ``None`` when the tracker had no gaze (NaN in the file)."""

    t_ms: int
    x: float | None
    y: float | None

    @classmethod
    def from_row(cls, row: Row) -> GazeSample:
        x, y = row.optional_number("x"), row.optional_number("y")
        if x is None or y is None:
            return cls(timestamp_ms(row), None, None)
        return cls(timestamp_ms(row), x, y)


@dataclass(frozen=True)
class TableEvent:
    """A ``start``, ``grasp``, ``release`` or ``end`` on the table; grasp and release name a block."""

    t_ms: int
    kind: TableEventKind
    block: int | None

    @classmethod
    def from_row(cls, row: Row) -> TableEvent:
        kind = row.text("event")
        if kind not in TABLE_EVENT_KINDS:
            raise RowError(f"event = {kind!r}, expected one of {list(TABLE_EVENT_KINDS)}")
        block: int | None = None
        if kind in ("grasp", "release"):
            block = row.integer("block_id", "block")
        return cls(timestamp_ms(row), cast(TableEventKind, kind), block)


@dataclass(frozen=True)
class BlockPose:
    """One block in one table state: its footprint's corners, its level (0 = on the plate), held."""

    corners: Corners
    level: int
    held: bool


@dataclass(frozen=True)
class TableState:
    """Every block's pose at one instant (the dataset writes one state per table event)."""

    t_ms: int
    blocks: dict[int, BlockPose]

    @classmethod
    def parser(cls, block_ids: list[int]) -> Callable[[Row], TableState]:
        """A ``from_row`` for a file with columns ``<n>_x0 ... <n>_level, <n>_holding`` per block."""

        def parse(row: Row) -> TableState:
            blocks = {
                b: BlockPose(
                    corners(row, f"{b}_"),
                    row.integer(f"{b}_level"),
                    row.integer(f"{b}_holding", f"{b}_held") != 0,
                )
                for b in block_ids
            }
            return cls(timestamp_ms(row), blocks)

        return parse


@dataclass(frozen=True)
class Instruction:
    """One step of a figure: move ``block`` from ``origin`` to ``destination`` at ``level``."""

    step: int
    block: int
    origin: Corners
    origin_level: int
    destination: Corners
    destination_level: int

    @classmethod
    def from_row(cls, row: Row) -> Instruction:
        return cls(
            step=row.integer("id"),
            block=row.integer("block"),
            origin=corners(row, "origin_"),
            origin_level=row.integer("origin_level"),
            destination=corners(row, "destin_", "destination_"),
            destination_level=row.integer("destin_level", "destination_level"),
        )


@dataclass(frozen=True)
class BlockInfo:
    """One of the Duplo blocks: ``shape`` cube (2 x 2 studs) or brick (2 x 4), and its colour."""

    id: int
    shape: str
    color: str

    @classmethod
    def from_row(cls, row: Row) -> BlockInfo:
        return cls(row.integer("id"), row.text("shape"), row.text("color"))


@dataclass(frozen=True)
class ParticipantInfo:
    """A row of ``setup/participants.csv``: setup, posture, calibration notes, recorded figures."""

    id: str
    setup: str
    position: str
    calibration: dict[str, str]
    recorded: dict[str, bool]

    @classmethod
    def parser(cls, figures: list[str]) -> Callable[[Row], ParticipantInfo]:
        def parse(row: Row) -> ParticipantInfo:
            calibration: dict[str, str] = {
                k: row.text(k) for k in ("pupil", "fovio", "tobii") if k in row.index
            }
            recorded = {f: row.text(f) == "1" for f in figures if f in row.index}
            return cls(row.text("id"), row.text("setup"), row.text("position"), calibration, recorded)

        return parse
