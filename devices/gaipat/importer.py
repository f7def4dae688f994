"""``blockcopy import gaipat``: every participant and figure of a GAIPAT directory as our recordings."""

from __future__ import annotations

import logging
import time
from pathlib import Path

from devices.gaipat.errors import GaipatError, LayoutError
from devices.gaipat.layout import FigureDir, Setup, discover, load_setup
from devices.gaipat.recording import ImportedFigure, write_figure
from devices.gaipat.report import ImportReport
from devices.gaipat.source import read_figure
from devices.gaipat.tables import Fault
from devices.gaipat.world import Figure

log = logging.getLogger(__name__)

SUMMARY_FILE = "import-summary.txt"
#: Skipped (and repaired) items logged one by one; the rest are in the summary file.
LOGGED_FAULTS = 100
EXIT_OK = 0
EXIT_NOTHING_IMPORTED = 1
EXIT_NOT_A_DATASET = 2


def import_figure(fig: FigureDir, setup: Setup, out: Path) -> tuple[ImportedFigure | None, list[Fault]]:
    """Read, convert and write one figure; ``None`` and the reason when it cannot be imported."""
    data = read_figure(fig, setup)
    if not data.states.rows or not data.events.rows:
        empty = "states.csv" if not data.states.rows else "events.csv"
        return None, [*data.faults, Fault(fig.table(empty), 0, "no readable rows: figure skipped")]
    try:
        figure = Figure.build(
            fig.figure,
            setup.figure_index(fig.figure),
            setup.instructions[fig.figure],
            setup.blocks,
            setup.table,
        )
    except GaipatError as err:
        return None, [*data.faults, Fault(fig.path, 0, f"figure skipped: {err}")]
    imported, faults = write_figure(fig, setup, data, figure, out)
    return imported, data.faults + faults


def import_gaipat(dataset: Path, out: Path, participants: list[str] | None = None) -> ImportReport:
    """Import and report; :class:`LayoutError` if ``dataset`` is not a GAIPAT directory."""
    start = time.monotonic()
    report = ImportReport(Path(dataset), Path(out))
    setup = load_setup(Path(dataset))
    figures, layout_faults = discover(setup, participants)
    report.add(setup.faults + layout_faults)
    for fig in figures:
        imported, faults = import_figure(fig, setup, Path(out))
        report.add(faults)
        if imported is not None:
            report.imported.append(imported)
            log.debug("wrote %s", imported.path)
    report.seconds = time.monotonic() - start
    return report


def import_gaipat_main(dataset: Path, out: Path, participants: list[str] | None) -> int:
    """Import ``dataset`` into ``out`` and log a summary (also written to ``out/import-summary.txt``).

    Exit status: 0 if at least one recording was written, 1 if none was, 2 if ``dataset`` is not a
    GAIPAT directory.
    """
    try:
        report = import_gaipat(dataset, out, participants)
    except LayoutError as err:
        log.error("%s", err)
        return EXIT_NOT_A_DATASET
    lines = report.lines()
    Path(out).mkdir(parents=True, exist_ok=True)
    (Path(out) / SUMMARY_FILE).write_text("\n".join(lines) + "\n")
    head, *_ = lines
    log.info("%s", head)
    for kind, faults in (("skipped", report.skipped), ("repaired", report.repaired)):
        for fault in faults[:LOGGED_FAULTS]:
            log.warning("%s %s", kind, fault)
        if len(faults) > LOGGED_FAULTS:
            log.warning("... %d more %s items", len(faults) - LOGGED_FAULTS, kind)
    log.info("full summary in %s", Path(out) / SUMMARY_FILE)
    return EXIT_OK if report.imported else EXIT_NOTHING_IMPORTED
