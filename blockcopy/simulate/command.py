"""``blockcopy simulate``: a whole simulated study under one directory, with a progress bar."""

from __future__ import annotations

import os
import time
from pathlib import Path

from blockcopy.simulate.plan import SimulationError, base_config, with_assistance
from blockcopy.simulate.pool import run_study, study_jobs
from blockcopy.simulate.session import TrialDone
from runtime.schema import ConfigError


def simulate_main(
    participants: int,
    trials: int,
    seed: int,
    out: Path,
    config: Path | None,
    practice: bool,
    workers: int | None,
    assist: str | None = None,
) -> int:
    """``blockcopy simulate``: write a whole simulated study under ``out``; 0 when every trial completed.

    ``assist``: every trial under this assistance policy (``off``, ``obey``, ``rebel``, ``random``),
    the predictor running in each session (``model: auto`` is trained and cached first)."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    console = Console(stderr=True)
    if participants < 1 or trials < 1 or seed < 0:
        console.print(
            f"simulate: need participants >= 1, trials >= 1, seed >= 0; got {participants}, {trials}, {seed}"
        )
        return 2
    try:
        base = with_assistance(base_config(config), assist)
        if base.assisted:
            from blockcopy.auto import resolve_auto_model

            base = resolve_auto_model(base)
        jobs = study_jobs(base, participants, trials, seed, practice, out)
    except (SimulationError, ConfigError) as err:
        console.print(f"simulate: {err}")
        return 2
    n_workers = workers or min(os.cpu_count() or 1, participants)
    total = participants * (trials + (1 if practice else 0))
    done: list[TrialDone] = []
    t0 = time.perf_counter()
    columns = (
        TextColumn("simulating"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("trials"),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=console) as bar:
        task = bar.add_task("trials", total=total)

        def report(d: TrialDone) -> None:
            done.append(d)
            bar.advance(task)

        results = run_study(jobs, n_workers, report)
    wall_s = time.perf_counter() - t0
    study_s = sum(d.session_s for d in done)
    messages = sum(d.messages for d in done)
    failures = [f for r in results for f in r.failures] + [
        f"{d.participant} {d.trial_name}: incomplete" for d in done if not d.completed
    ]
    console.print(
        f"{len(done)} trials, {messages:,} messages, {study_s / 60:.1f} min of study time in {wall_s:.1f} s "
        f"({study_s / wall_s:.0f}x real time, {n_workers} workers) under {out}"
    )
    for f in failures:
        console.print(f"simulate: {f}")
    return 0 if not failures else 1
