"""Finding what a GAIPAT directory holds, and checking it against the dataset's README.

The layout (README, "Dataset"): ``setup/`` with ``blocks.csv``, ``display.csv``,
``participants.csv`` and ``instructions_<figure>.csv`` per figure; ``participants/<id>/<figure>/``
with ``table/{events,gazepoints,states}.csv`` and ``screen/gazepoints.csv`` (the importer reads
these; ``pupil_info.csv`` and the screen's ``events``/``states`` may be there and are not needed).
Participants and figures are discovered from the tree, never assumed: any number of participants,
any figure that has an instructions file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from devices.gaipat.errors import LayoutError
from devices.gaipat.frame import PlaneFrame, table_frame
from devices.gaipat.records import BlockInfo, Instruction, ParticipantInfo
from devices.gaipat.tables import Fault, read_table

SETUP_FILES = ("blocks.csv", "display.csv", "participants.csv")
TABLE_FILES = ("events.csv", "gazepoints.csv", "states.csv")
SCREEN_FILES = ("gazepoints.csv",)
INSTRUCTIONS_PREFIX = "instructions_"
INSTRUCTION_COLUMNS = ["id", "block", "origin_level", "destin_level|destination_level"]


@dataclass(frozen=True)
class FigureDir:
    """One participant's recording of one figure: ``participants/<participant>/<figure>/``."""

    participant: str
    figure: str
    path: Path

    def table(self, name: str) -> Path:
        return self.path / "table" / name

    def screen(self, name: str) -> Path:
        return self.path / "screen" / name


@dataclass(frozen=True)
class Setup:
    """Everything in ``setup/`` the importer uses; ``faults``: rows that could not be read."""

    root: Path
    table: PlaneFrame
    blocks: dict[int, BlockInfo]
    instructions: dict[str, tuple[Instruction, ...]]
    participants: dict[str, ParticipantInfo]
    figure_order: tuple[str, ...]
    faults: list[Fault] = field(default_factory=list)

    def figure_index(self, figure: str) -> int:
        return self.figure_order.index(figure)


def _require(path: Path, what: str) -> Path:
    if not path.exists():
        raise LayoutError(f"{path}: missing ({what}); is this a GAIPAT dataset directory?")
    return path


def _figure_order(participants_csv: Path, figures: set[str]) -> tuple[str, ...]:
    """The figures in ``participants.csv``'s column order (the order participants built them), then
    any other figure that has instructions, by name."""
    with participants_csv.open() as f:
        header = [h.strip() for h in f.readline().split(",")]
    ordered = [h for h in header if h in figures]
    return (*ordered, *sorted(figures - set(ordered)))


def load_setup(dataset: Path) -> Setup:
    """Read ``dataset/setup``; :class:`LayoutError` if a file the import needs is missing."""
    setup_dir = _require(dataset / "setup", "the setup folder")
    for name in SETUP_FILES:
        _require(setup_dir / name, f"setup file {name}")
    faults: list[Fault] = []
    blocks_table = read_table(setup_dir / "blocks.csv", ["id", "shape", "color"], BlockInfo.from_row)
    faults += blocks_table.faults
    instructions: dict[str, tuple[Instruction, ...]] = {}
    for path in sorted(setup_dir.glob(f"{INSTRUCTIONS_PREFIX}*.csv")):
        table = read_table(path, INSTRUCTION_COLUMNS, Instruction.from_row)
        figure = path.stem[len(INSTRUCTIONS_PREFIX) :]
        if table.faults or not table.rows:
            faults += table.faults or [Fault(path, 0, "no steps")]
            faults.append(
                Fault(path, 0, f"figure {figure!r} cannot be imported: its instructions are incomplete")
            )
            continue
        instructions[figure] = tuple(table.records)
    if not instructions:
        raise LayoutError(f"{setup_dir}: no readable {INSTRUCTIONS_PREFIX}<figure>.csv")
    order = _figure_order(setup_dir / "participants.csv", set(instructions))
    people = read_table(
        setup_dir / "participants.csv", ["id", "setup", "position"], ParticipantInfo.parser(list(order))
    )
    faults += people.faults
    return Setup(
        root=dataset,
        table=table_frame(setup_dir / "display.csv"),
        blocks={b.id: b for b in blocks_table.records},
        instructions=instructions,
        participants={p.id: p for p in people.records},
        figure_order=order,
        faults=faults,
    )


def _id_key(name: str) -> tuple[int, str]:
    return (int(name), name) if name.isdigit() else (1 << 62, name)


def _figure_fault(fig: FigureDir, setup: Setup) -> Fault | None:
    if fig.figure not in setup.instructions:
        return Fault(
            fig.path, 0, f"unknown figure {fig.figure!r}: no setup/{INSTRUCTIONS_PREFIX}{fig.figure}.csv"
        )
    missing = [f"table/{n}" for n in TABLE_FILES if not fig.table(n).is_file()]
    missing += [f"screen/{n}" for n in SCREEN_FILES if not fig.screen(n).is_file()]
    if missing:
        return Fault(fig.path, 0, f"figure folder lacks {missing}")
    return None


def _participant_figures(folder: Path, setup: Setup) -> tuple[list[FigureDir], list[Fault]]:
    order = {name: i for i, name in enumerate(setup.figure_order)}
    subdirs = sorted(
        (p for p in folder.iterdir() if p.is_dir()), key=lambda p: (order.get(p.name, len(order)), p.name)
    )
    if not subdirs:
        return [], [Fault(folder, 0, "participant folder without data (no figure folders)")]
    figures: list[FigureDir] = []
    faults: list[Fault] = []
    for sub in subdirs:
        fig = FigureDir(folder.name, sub.name, sub)
        fault = _figure_fault(fig, setup)
        if fault is None:
            figures.append(fig)
        else:
            faults.append(fault)
    info = setup.participants.get(folder.name)
    present = {p.name for p in subdirs}
    if info is not None:
        for figure, recorded in info.recorded.items():
            if recorded and figure not in present:
                faults.append(
                    Fault(folder / figure, 0, "missing figure: recorded per setup/participants.csv")
                )
    return figures, faults


def discover(setup: Setup, wanted: list[str] | None = None) -> tuple[list[FigureDir], list[Fault]]:
    """Every importable figure folder (of ``wanted`` participants only, if given) and what was not."""
    root = _require(setup.root / "participants", "the participants folder")
    folders = {p.name: p for p in root.iterdir() if p.is_dir()}
    faults = [Fault(p, 0, "not a participant folder") for p in sorted(root.iterdir()) if not p.is_dir()]
    names = sorted(folders, key=_id_key) if wanted is None else list(dict.fromkeys(wanted))
    figures: list[FigureDir] = []
    for name in names:
        if name not in folders:
            faults.append(Fault(root / name, 0, "no such participant folder"))
            continue
        found, missed = _participant_figures(folders[name], setup)
        figures += found
        faults += missed
    if wanted is None:
        absent = [
            p for p, info in setup.participants.items() if any(info.recorded.values()) and p not in folders
        ]
        if absent:
            ids = ", ".join(sorted(absent, key=_id_key))
            faults.append(
                Fault(
                    root,
                    0,
                    f"{len(absent)} participants with recorded figures in "
                    f"setup/participants.csv have no folder here: {ids}",
                )
            )
    return figures, faults
