"""The launcher's live status view: trial, pieces placed, per-stream rates, which roles are alive."""

from __future__ import annotations

import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from rich.console import Console
from rich.live import Live
from rich.table import Table

from runtime.bus import HEARTBEAT_S
from runtime.messages import GameEvent, GameState, IntentPrediction, RoleStatus

#: A role whose heartbeat is older than this is shown as not responding.
STALE_S = 5 * HEARTBEAT_S


@dataclass
class StatusBoard:
    """What the launcher knows about the session; updated from zenoh's thread."""

    roles: list[str]
    trials: int
    status: dict[str, RoleStatus] = field(default_factory=dict)
    seen_at: dict[str, float] = field(default_factory=dict)
    exited: dict[str, int] = field(default_factory=dict)
    restarts: dict[str, int] = field(default_factory=dict)
    trial: tuple[int, str] | None = None
    completed: int = 0
    placed: int = 0
    to_place: int = 0
    highlight: str | None = None
    prediction: str | None = None
    last_event: GameEvent | None = None

    #: When each role last sent something new (its ``sent:*`` counters grew), and the game placed.
    progress_at: dict[str, float] = field(default_factory=dict)
    _sent: dict[str, int] = field(default_factory=dict)

    def update_status(self, msg: RoleStatus, now: float) -> None:
        self.status[msg.role] = msg
        self.seen_at[msg.role] = now
        sent = sum(v for k, v in msg.counters.items() if k.startswith("sent:") and not k.endswith("/clock"))
        if sent and sent != self._sent.get(msg.role):  # a role that sends no data is never stalled
            self._sent[msg.role], self.progress_at[msg.role] = sent, now

    def update_game(self, msg: GameState) -> None:
        if msg.placed != self.placed:
            self.progress_at["placements"] = time.monotonic()
        self.placed, self.to_place, self.highlight = msg.placed, msg.to_place, msg.highlight_id

    def stalled(self, now: float, min_s: float) -> list[tuple[str, float]]:
        """What has made no progress for ``min_s`` or more: (role or ``placements``, seconds)."""
        ages = [(what, now - at) for what, at in self.progress_at.items() if now - at >= min_s]
        return sorted(ages, key=lambda item: -item[1])

    def update_prediction(self, msg: IntentPrediction) -> None:
        best = max((c.probability for c in msg.candidates), default=0.0)
        self.prediction = f"{msg.action} {msg.predicted_id} (p = {best:.2f}, {msg.compute_ns / 1e6:.2f} ms)"

    def state_of(self, role: str) -> str | None:
        s = self.status.get(role)
        return s.state if s is not None else None

    def detail_of(self, role: str) -> str | None:
        s = self.status.get(role)
        return s.detail if s is not None else None

    def alive(self, role: str, now: float) -> bool:
        return role in self.seen_at and now - self.seen_at[role] < STALE_S and role not in self.exited

    def rates(self) -> dict[str, float]:
        rec = self.status.get("recorder")
        return dict(rec.rates_hz) if rec is not None else {}

    def errors(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for role, s in self.status.items():
            n = sum(v for k, v in s.counters.items() if k.startswith(("rejected", "handler_errors", "bad_")))
            if n:
                out[role] = n
        return out

    def render(self) -> Table:
        now = time.monotonic()
        table = Table(title="block copy session", expand=False)
        table.add_column("what")
        table.add_column("value")
        trial = f"{self.trial[0] + 1}/{self.trials} {self.trial[1]}" if self.trial else "starting"
        table.add_row("trial", f"{trial} (completed {self.completed})")
        table.add_row("placed", f"{self.placed}/{self.to_place or 19}")
        if self.prediction:
            table.add_row("prediction", self.prediction)
        alive = " ".join(f"[{'green' if self.alive(r, now) else 'red'}]{r}[/]" for r in self.roles)
        table.add_row("roles", alive)
        for key, hz in sorted(self.rates().items()):
            table.add_row(key.split("/", 2)[-1], f"{hz:.1f} Hz")
        for role, n in self.errors().items():
            table.add_row(f"errors {role}", str(n))
        for role, n in self.restarts.items():
            table.add_row(f"restarts {role}", str(n))
        return table

    def line(self) -> str:
        trial = f"{self.trial[0] + 1}/{self.trials} {self.trial[1]}" if self.trial else "starting"
        line = f"trial {trial}: placed {self.placed}/{self.to_place or 19}, completed {self.completed}"
        return line + (f"; predicted {self.prediction}" if self.prediction else "")


class StatusView:
    """A rich live table on a terminal; a progress line every few seconds otherwise."""

    def __init__(self, board: StatusBoard, enabled: bool, period_s: float = 5.0):
        self.board, self.enabled, self.period_s = board, enabled, period_s
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._live: Live | None = None

    def __enter__(self) -> StatusView:
        if self.enabled:
            self._live = Live(self.board.render(), console=Console(), refresh_per_second=4)
            self._live.__enter__()
        self._thread = threading.Thread(target=self._loop, name="status-view", daemon=True)
        self._thread.start()
        return self

    def _loop(self) -> None:
        period = 0.25 if self.enabled else self.period_s
        while not self._stop.wait(period):
            if self._live is not None:
                self._live.update(self.board.render())
            else:
                print(self.board.line(), file=sys.stderr, flush=True)

    def __exit__(self, *exc: Any) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1)
        if self._live is not None:
            self._live.update(self.board.render())
            self._live.__exit__(None, None, None)
            self._live = None
