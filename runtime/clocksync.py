"""Clock offsets across hosts, measured live the way Lab Streaming Layer does.

The launcher's bus answers queries on ``bc/<session>/@clock`` with its host time in ns. Every other
bus sends a burst of :data:`BURST` queries at start and every :data:`SYNC_PERIOD_S`, and keeps the
sample with the shortest round trip: with ``t0`` the local send time, ``ts`` the server's time and
``t1`` the local receive time, ``offset = ts - (t0 + t1) / 2``, wrong by at most half the round
trip. The bus applies the offset to its :class:`SessionClock` and publishes it as a
:class:`ClockOffset`, so the recording holds every measurement (see :mod:`runtime.clockcorrect`).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import zenoh

from runtime.clock import SessionClock

log = logging.getLogger(__name__)

BURST = 8
SYNC_PERIOD_S = 5.0
RETRY_S = 1.0  # until the first measurement succeeds
QUERY_TIMEOUT_S = 0.5


@dataclass(frozen=True)
class ClockSample:
    """One query: the server's offset from the local clock and the query's round trip."""

    offset_ns: int
    rtt_ns: int

    @classmethod
    def from_times(cls, t0_ns: int, server_ns: int, t1_ns: int) -> ClockSample:
        return cls(server_ns - (t0_ns + t1_ns) // 2, t1_ns - t0_ns)


def best_sample(samples: Iterable[ClockSample]) -> ClockSample | None:
    """The sample with the shortest round trip (the least uncertain), or None for none."""
    return min(samples, key=lambda s: s.rtt_ns, default=None)


def serve_clock(session: zenoh.Session, key: str, clock: SessionClock) -> zenoh.Queryable[None]:
    """Answer every query on ``key`` with this host's (corrected) time in ns, as ASCII digits."""

    def on_query(query: zenoh.Query) -> None:
        query.reply(key, str(clock.source_ns() + clock.offset_ns).encode())

    return session.declare_queryable(key, on_query)


def query_once(session: zenoh.Session, key: str, source_ns: Callable[[], int]) -> ClockSample | None:
    """One round trip to the clock server; None when nobody answers or the answer is not a time."""
    t0 = source_ns()
    for reply in session.get(key, timeout=QUERY_TIMEOUT_S):
        t1 = source_ns()
        if reply.ok is None:
            continue
        try:
            server_ns = int(reply.ok.payload.to_bytes())
        except ValueError:
            log.warning("clock server on %s sent a reply that is not a time", key)
            return None
        return ClockSample.from_times(t0, server_ns, t1)
    return None


def measure(
    session: zenoh.Session, key: str, source_ns: Callable[[], int], burst: int = BURST
) -> ClockSample | None:
    """The best of a burst of queries, or None if none was answered."""
    return best_sample(s for s in (query_once(session, key, source_ns) for _ in range(burst)) if s)


class ClockSync:
    """Measures at start (synchronously) and then periodically on its own thread.

    ``on_sample(sample, previous_offset_ns)`` runs after each measurement has been applied.
    """

    def __init__(
        self,
        session: zenoh.Session,
        key: str,
        clock: SessionClock,
        on_sample: Callable[[ClockSample, int], None],
        period_s: float = SYNC_PERIOD_S,
    ):
        self._session, self._key, self._clock = session, key, clock
        self._on_sample, self._period_s = on_sample, period_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="clock-sync", daemon=True)
        self.synced = False
        self.failures = 0

    def start(self) -> None:
        if not self.sync_once():
            log.info("no clock server on %s yet: retrying every %.0f s", self._key, RETRY_S)
        self._thread.start()

    def sync_once(self) -> bool:
        samples = []
        for _ in range(BURST):
            if self._stop.is_set():  # closing: do not wait out the queries' timeouts
                return False
            sample = query_once(self._session, self._key, self._clock.source_ns)
            if sample is not None:
                samples.append(sample)
        sample = best_sample(samples)
        if sample is None:
            self.failures += 1
            return False
        previous = self._clock.offset_ns
        self._clock.set_offset(sample.offset_ns)
        self.synced = True
        self._on_sample(sample, previous)
        return True

    def _run(self) -> None:
        while not self._stop.wait(self._period_s if self.synced else RETRY_S):
            try:
                self.sync_once()
            except zenoh.ZError as err:  # the session is closing
                log.debug("clock sync stopped: %s", err)
                return

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2 * QUERY_TIMEOUT_S)
