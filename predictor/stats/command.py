"""``blockcopy stats``: measure recordings, print the table, write the JSON and the plots."""

from __future__ import annotations

import json
from pathlib import Path

from predictor.errors import DatasetError
from predictor.stats.measures import measure, summarise
from predictor.stats.output import table, write_plots
from runtime.recording import RecordingError


def stats_main(
    recordings: list[Path], json_out: Path | None, plots: Path | None, include_practice: bool
) -> int:
    """``blockcopy stats``: print the table; write the JSON and the plots when asked."""
    from rich.console import Console

    console = Console()
    try:
        m = measure(recordings, include_practice)
    except (DatasetError, RecordingError) as err:
        console.print(f"stats: {err}")
        return 2
    stats = summarise(m)
    console.print(table(stats))
    if json_out is not None:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        json_out.write_text(json.dumps(stats, indent=2, sort_keys=True))
    if plots is not None:
        write_plots(m, plots)
    return 0
