"""Progress of ``blockcopy train`` and ``blockcopy evaluate``: a bar on a terminal, a line per stage
otherwise (a log file, CI).

The commands enter :func:`reporting`; the stages they run (loading, the folds, fitting) call
:func:`stage` and advance it. Outside :func:`reporting` (the library used from Python, the tests)
a stage reports nothing, so nothing has to be passed down the call chain.
"""

from __future__ import annotations

import contextvars
import logging
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, Protocol

log = logging.getLogger("predictor")


class Stage(Protocol):
    def advance(self, n: int = 1) -> None: ...


class _Silent:
    def advance(self, n: int = 1) -> None:
        pass


class _Lines:
    """A line when the stage starts, at every quarter and when it ends."""

    def __init__(self, command: str, label: str, total: int) -> None:
        self.command, self.label, self.total = command, label, max(total, 1)
        self.done = 0
        self.next_quarter = 1
        self.t0 = time.perf_counter()
        log.info("%s: %s (%d)", command, label, total)

    def advance(self, n: int = 1) -> None:
        self.done += n
        while self.next_quarter <= 4 and self.done * 4 >= self.next_quarter * self.total:
            if self.next_quarter < 4:
                log.info("%s: %s %d/%d", self.command, self.label, self.done, self.total)
            else:
                log.info("%s: %s done in %.1f s", self.command, self.label, time.perf_counter() - self.t0)
            self.next_quarter += 1


class _Bar:
    def __init__(self, progress: Any, label: str, total: int) -> None:
        self.progress = progress
        self.task = progress.add_task(label, total=max(total, 1))

    def advance(self, n: int = 1) -> None:
        self.progress.advance(self.task, n)


_current: contextvars.ContextVar[tuple[str, Any] | None] = contextvars.ContextVar("progress", default=None)


@contextmanager
def reporting(command: str, bar: bool | None = None) -> Iterator[None]:
    """Report the stages run inside as ``command``'s: a rich progress bar when stderr is a
    terminal (``bar`` None) or ``bar`` is True, else log lines."""
    use_bar = sys.stderr.isatty() if bar is None else bar
    if not use_bar:
        token = _current.set((command, None))
        try:
            yield
        finally:
            _current.reset(token)
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    columns = (
        TextColumn(f"{command}: {{task.description}}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    )
    with Progress(*columns, transient=False) as progress:
        token = _current.set((command, progress))
        try:
            yield
        finally:
            _current.reset(token)


def stage(label: str, total: int) -> Stage:
    """A stage of ``total`` steps of the command being reported (silent when none is)."""
    current = _current.get()
    if current is None:
        return _Silent()
    command, progress = current
    return _Lines(command, label, total) if progress is None else _Bar(progress, label, total)
