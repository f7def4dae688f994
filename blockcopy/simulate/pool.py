"""Many simulated sessions: one per participant, on a ``spawn`` pool of worker processes (one per
core), with each finished trial reported back as it happens."""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from blockcopy.simulate.plan import check_config, participant_config
from blockcopy.simulate.session import BatchSession, TrialDone
from runtime.config import SessionConfig

_progress_queue: Any = None


def _init_worker(progress: Any) -> None:
    global _progress_queue
    _progress_queue = progress


def _report(done: TrialDone) -> None:
    if _progress_queue is not None:
        _progress_queue.put(done)


@dataclass(frozen=True)
class SessionJob:
    """One participant's session, as handed to a worker process."""

    config_json: str
    out_dir: str


@dataclass(frozen=True)
class SessionResult:
    files: list[str]
    failures: list[str]


def run_session(job: SessionJob, report: Callable[[TrialDone], None] | None = None) -> SessionResult:
    """Play one session (in a worker process or in this one)."""
    from runtime.config import load_config_json

    session = BatchSession(load_config_json(job.config_json), Path(job.out_dir), report or _report)
    files = session.run()
    return SessionResult([str(p) for p in files], session.failures)


def study_jobs(
    base: SessionConfig, participants: int, trials: int, seed: int, practice: bool, out: Path
) -> list[SessionJob]:
    """Every participant's session of a study."""
    check_config(base)
    return [
        SessionJob(participant_config(base, k, seed, trials, practice).to_json(), str(out))
        for k in range(1, participants + 1)
    ]


def run_study(
    jobs: list[SessionJob], workers: int, report: Callable[[TrialDone], None]
) -> list[SessionResult]:
    """Run ``jobs`` on ``workers`` processes (1: in this process), calling ``report`` per trial."""
    if workers <= 1 or len(jobs) <= 1:
        return [run_session(job, report) for job in jobs]
    ctx = multiprocessing.get_context("spawn")
    progress = ctx.Queue()
    with ctx.Pool(min(workers, len(jobs)), initializer=_init_worker, initargs=(progress,)) as pool:
        pending = pool.map_async(run_session, jobs, chunksize=1)
        reported = 0
        while not pending.ready():
            pending.wait(0.1)
            while not progress.empty():
                report(progress.get())
                reported += 1
        results = pending.get()
        # a report put just before its worker finished may still be in the queue's pipe
        expected = sum(len(r.files) for r in results)
        while reported < expected:
            report(progress.get(timeout=30))
            reported += 1
    return results
