"""The session bus: one zenoh session per process, typed publishers and validating subscribers.

Every role opens a :class:`Bus` (a context manager). It declares the role's liveliness token,
publishes a heartbeat with the role's counters on ``@status`` (liveliness alone cannot show a hung
process: zenoh's own threads keep answering), stamps every published message with its ``seq``, and
decodes and validates every received payload against its message type: a bad one is counted,
logged at a limited rate, and never reaches the handler. It also keeps its host's clock on the
launcher's (:mod:`runtime.clocksync`), and joins a secured bus as a client
(:mod:`runtime.security`).
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import socket
import threading
import time
from collections import defaultdict, deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Generic, Literal, TypeVar

import msgspec
import zenoh

from runtime.clock import SessionClock
from runtime.clocksync import ClockSample, ClockSync, serve_clock
from runtime.keys import SessionKeys
from runtime.messages import (
    MAX_BATCH,
    MAX_PAYLOAD_BYTES,
    ClockOffset,
    Message,
    MessageError,
    OutOfRange,
    RoleStatus,
    ahead_of_clock,
    decode,
    encode,
    encode_batch,
    split_batch,
)
from runtime.security import ClientSecurity
from runtime.streams import Stream, clock_stream

log = logging.getLogger(__name__)

M = TypeVar("M", bound=Message)
T = TypeVar("T")
HEARTBEAT_S = 0.2
#: How long a session waits for the router to accept it before ``zenoh.open`` fails.
CONNECT_TIMEOUT_MS = 10_000
#: How far back a heartbeat thread's lateness (``RoleStatus.beat_lag_ms``) is remembered.
BEAT_LAG_WINDOW_S = 10.0


def zenoh_config(
    mode: str, listen: list[str], connect: list[str], multicast_scouting: bool = False
) -> zenoh.Config:
    """A zenoh config with explicit endpoints and, by default, no multicast discovery."""
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("listen/endpoints", json.dumps(listen))
    conf.insert_json5("connect/endpoints", json.dumps(connect))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(multicast_scouting))
    return conf


@dataclass(frozen=True)
class BusSettings:
    """Where a role's session connects; handed to every role by the launcher."""

    session_id: str
    connect: tuple[str, ...]
    multicast_scouting: bool = False
    #: TLS and credentials on a secured bus (see :mod:`runtime.security`).
    security: ClientSecurity | None = None

    def zenoh_config(self) -> zenoh.Config:
        """A client session of the session's router: every sample takes one path, role →
        router → role. Peers would also link to each other directly as gossip finds them, so a
        sample's route could change while a trial runs; a loaded peer-mode run lost ten game
        states in the middle of one of 30 trials. On a secured bus the router is also the access
        control."""
        if not self.connect:  # no router to join: a session of its own (a test, a tool)
            return zenoh_config("peer", ["tcp/127.0.0.1:0"], [], self.multicast_scouting)
        conf = zenoh_config("client", [], list(self.connect), self.multicast_scouting)
        # a role may start before the router listens (a test, a remote PC): wait for it, bounded
        conf.insert_json5("connect/timeout_ms", json.dumps(CONNECT_TIMEOUT_MS))
        conf.insert_json5("connect/retry", json.dumps({"period_init_ms": 50, "period_max_ms": 500}))
        if self.security is not None:
            self.security.apply(conf)
        return conf


class RecentMax:
    """The largest value added over the last ``window_s`` seconds (of the caller's clock)."""

    def __init__(self, window_s: float):
        self.window_s = window_s
        self._items: deque[tuple[float, float]] = deque()

    def add(self, value: float, now: float) -> None:
        while self._items and self._items[-1][1] <= value:
            self._items.pop()  # a larger newer value outlives every smaller older one
        self._items.append((now, value))

    def value(self, now: float | None = None) -> float:
        now = time.monotonic() if now is None else now
        while self._items and now - self._items[0][0] > self.window_s:
            self._items.popleft()
        return max(0.0, self._items[0][1]) if self._items else 0.0


class RateLimitedLog:
    """Logs a fault kind at most once per ``period_s``, with how many were suppressed."""

    def __init__(self, logger: logging.Logger, period_s: float = 5.0):
        self._log, self._period = logger, period_s
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = defaultdict(int)

    def warn(self, kind: str, text: str) -> None:
        now = time.monotonic()
        if now - self._last.get(kind, -1e9) >= self._period:
            extra = f" ({self._suppressed[kind]} more since)" if self._suppressed[kind] else ""
            self._log.warning("%s%s", text, extra)
            self._last[kind] = now
            self._suppressed[kind] = 0
        else:
            self._suppressed[kind] += 1


class Inbox(Generic[T]):
    """What zenoh's threads (or a device SDK's) hand a role's main loop: the items of one or more
    streams, in arrival order, taken in batches. ``put`` is the callback: short, it only queues.

    ``bound``: the most it holds (``None``: unbounded). When full, ``when_full`` says what ``put``
    does: ``block`` waits until the main loop has taken some, which pushes back through zenoh to the
    publishers (congestion control BLOCK) so that nothing is lost (the recorder); ``drop`` drops
    the item and counts it in :attr:`dropped`.
    """

    def __init__(self, bound: int | None = None, when_full: Literal["block", "drop"] = "block") -> None:
        self.bound, self.when_full = bound, when_full
        # a deque under one condition, not a queue.Queue: a zenoh sample carries a batch of up to
        # 256 messages, and one lock and one wake-up per batch (put_many) instead of one per
        # message cost a loaded recorder most of its time
        self._items: deque[T] = deque()
        self._cond = threading.Condition(threading.Lock())
        self.dropped = 0

    def put(self, item: T) -> None:
        self.put_many((item,))

    def put_many(self, items: Sequence[T]) -> None:
        """Queue ``items`` in order: when bounded and full, wait for room (``block``, item by
        item as room comes) or drop what does not fit (``drop``)."""
        if not items:
            return
        with self._cond:
            if self.bound is None:
                self._items.extend(items)
            elif self.when_full == "drop":
                room = max(0, self.bound - len(self._items))
                self._items.extend(items[:room])
                self.dropped += max(0, len(items) - room)
            else:
                i = 0
                while i < len(items):
                    while len(self._items) >= self.bound:
                        self._cond.wait()
                    room = self.bound - len(self._items)
                    self._items.extend(items[i : i + room])
                    i += room
                    self._cond.notify_all()
                return
            self._cond.notify_all()

    def take(self, timeout_s: float = 0.0, limit: int | None = None) -> list[T]:
        """Everything queued, at most ``limit`` items; if nothing is, wait up to ``timeout_s`` for
        the first."""
        with self._cond:
            if not self._items and timeout_s > 0:
                self._cond.wait_for(lambda: bool(self._items), timeout_s)
            n = len(self._items) if limit is None else min(limit, len(self._items))
            if n == len(self._items):
                items = list(self._items)
                self._items.clear()
            else:
                pop = self._items.popleft
                items = [pop() for _ in range(n)]
            if items and self.bound is not None:
                self._cond.notify_all()  # room for a put that waits
            return items

    def batches(self, stop: threading.Event, timeout_s: float, limit: int | None = None) -> Iterator[list[T]]:
        """Batches as :meth:`take` gives them (empty ones too, every ``timeout_s``: the loop stays
        live) until ``stop`` is set."""
        while not stop.is_set():
            yield self.take(timeout_s, limit)

    def empty(self) -> bool:
        with self._cond:
            return not self._items


class Publisher(Generic[M]):
    """Publishes one message type on one key, numbering the samples 0, 1, 2, …"""

    def __init__(self, bus: Bus, key: str, cls: type[M], block: bool = True):
        self.key, self.cls, self._bus, self._seq = key, cls, bus, 0
        bus.published_keys.add(key)
        self._lock = threading.Lock()
        cc = zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP
        self._pub = bus.session.declare_publisher(
            key, congestion_control=cc, reliability=zenoh.Reliability.RELIABLE
        )

    def publish(self, msg: M) -> M:
        """Stamp ``msg`` with the next ``seq``, publish it, and return the stamped message."""
        with self._lock:
            stamped = msgspec.structs.replace(msg, seq=self._seq)
            self._seq += 1
            with self._bus.waiting_on_bus():
                self._pub.put(encode(stamped))
        self._bus.count(f"sent:{self.key}")
        return stamped

    def publish_many(self, msgs: Sequence[M]) -> list[M]:
        """Stamp and publish ``msgs`` in order as few zenoh samples (:func:`encode_batch`):
        what a subscriber receives is the same messages, one by one. For samples that are ready
        at once; return the stamped messages."""
        out: list[M] = []
        with self._lock:
            i = 0
            while i < len(msgs):
                encoded: list[bytes] = []
                size = 2
                while i < len(msgs) and len(encoded) < MAX_BATCH:
                    stamped = msgspec.structs.replace(msgs[i], seq=self._seq)
                    data = encode(stamped)
                    if encoded and size + len(data) + 1 > MAX_PAYLOAD_BYTES:
                        break
                    self._seq += 1
                    encoded.append(data)
                    out.append(stamped)
                    size += len(data) + 1
                    i += 1
                with self._bus.waiting_on_bus():
                    self._pub.put(encode_batch(encoded))
        if out:
            self._bus.count(f"sent:{self.key}", len(out))
        return out

    @property
    def matching(self) -> bool:
        status: Any = self._pub.matching_status  # an object, always truthy: read .matching
        return bool(status.matching)


class Bus:
    """A role's zenoh session; use as a context manager.

    ``serve_clock``: answer clock queries (the launcher, the host of the epoch); every other bus
    measures its offset from that clock at start and every few seconds, applies it to ``clock``
    and publishes it on ``<role>/clock``.
    """

    def __init__(
        self,
        settings: BusSettings,
        role: str,
        clock: SessionClock,
        loop_age_s: Callable[[], float] | None = None,
        serve_clock: bool = False,
    ):
        self.settings, self.role, self.clock = settings, role, clock
        self.serve_clock = serve_clock
        self.published_keys: set[str] = set()
        self._clock_sync: ClockSync | None = None
        self._loop_age_s = loop_age_s
        self.keys = SessionKeys(settings.session_id)
        self.counters: dict[str, int] = defaultdict(int)
        self.rates_hz: dict[str, float] = {}
        self.state = "starting"
        self.detail = ""
        self._behind_ns = 0
        self._faults = RateLimitedLog(log)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._session: zenoh.Session | None = None
        self._declared: list[Any] = []
        self._heartbeat: threading.Thread | None = None
        self._beat_lag = RecentMax(BEAT_LAG_WINDOW_S)
        self._put_since: float | None = None
        self._put_ended: float | None = None

    # --- lifetime ---
    def __enter__(self) -> Bus:
        self._session = zenoh.open(self.settings.zenoh_config())
        self._token = self.session.liveliness().declare_token(self.keys.alive(self.role))
        # Heartbeats go ahead of data (a burst of samples must not delay them) and are never
        # queued: a late one is worth nothing, the next one follows in HEARTBEAT_S.
        self._status_pub = self.session.declare_publisher(
            self.keys.status(self.role),
            congestion_control=zenoh.CongestionControl.DROP,
            priority=zenoh.Priority.INTERACTIVE_HIGH,
            express=True,
        )
        self._status_seq = 0
        self._heartbeat = threading.Thread(target=self._beat, name=f"{self.role}-heartbeat", daemon=True)
        self._heartbeat.start()
        if self.serve_clock:
            self._declared.append(serve_clock(self.session, self.keys.clock, self.clock))
        else:
            self._clock_pub = self.publisher(clock_stream(self.role))
            self._clock_sync = ClockSync(self.session, self.keys.clock, self.clock, self._on_clock_sample)
            self._clock_sync.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._session is None:
            return
        self._stop.set()
        if self._clock_sync is not None:
            self._clock_sync.close()
        if self._heartbeat is not None:
            self._heartbeat.join(timeout=2)
        self.send_status()
        for d in reversed(self._declared):
            with contextlib.suppress(zenoh.ZError):
                d.undeclare()
        self._declared.clear()
        self._token.undeclare()
        self._session.close()
        self._session = None

    @property
    def session(self) -> zenoh.Session:
        if self._session is None:
            raise RuntimeError("bus is not open")
        return self._session

    # --- status ---
    def count(self, name: str, n: int = 1) -> None:
        with self._lock:
            self.counters[name] += n

    @contextlib.contextmanager
    def waiting_on_bus(self) -> Iterator[None]:
        """Mark the main thread as waiting in a blocking put: a slow subscriber holding it back
        (congestion control BLOCK) is load elsewhere, not a hang of this role's loop."""
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        self._put_since = time.monotonic()
        try:
            yield
        finally:
            self._put_since, self._put_ended = None, time.monotonic()

    def loop_age_s(self) -> float:
        """How long the main loop has gone without checking in, not counting a put it waits in."""
        if self._loop_age_s is None:
            return 0.0
        age, now = self._loop_age_s(), time.monotonic()
        since, ended = self._put_since, self._put_ended
        if since is not None:  # waiting in a put now
            return max(0.0, age - (now - since))
        # A put that has just returned: the loop goes on from then. Without this, a heartbeat taken
        # between a put of seconds (a slow receiver) and the loop's next check-in reported those
        # seconds as loop age, and a live eye tracker was killed as hung ("silent for 3872 ms").
        return min(age, now - ended) if ended is not None else age

    def set_counts(self, counts: Mapping[str, int]) -> None:
        """Report counters kept elsewhere (a model's own) with the heartbeat, as they are now."""
        with self._lock:
            self.counters.update(counts)

    def fault(self, kind: str, text: str) -> None:
        """Count a fault under ``kind`` and log it at a limited rate."""
        self.count(kind)
        self._faults.warn(kind, text)

    def note_behind(self, behind_ns: int) -> None:
        """How far behind the session clock (ns) what the main loop acts on now is: the most since
        the last heartbeat goes out with it (``RoleStatus.behind_ms``, read by the pace)."""
        if behind_ns > self._behind_ns:
            self._behind_ns = behind_ns

    def set_state(self, state: str, detail: str = "") -> None:
        self.state, self.detail = state, detail
        self.send_status()

    def send_status(self) -> None:
        with self._lock:
            counters = dict(self.counters)
        behind_ns, self._behind_ns = self._behind_ns, 0
        msg = RoleStatus(
            t_ns=self.clock.now_ns(),
            seq=self._status_seq,
            role=self.role,
            pid=os.getpid(),
            state=self.state,  # type: ignore[arg-type]
            counters=counters,
            rates_hz=dict(self.rates_hz),
            detail=self.detail,
            loop_age_ms=int(1000 * self.loop_age_s()),
            beat_lag_ms=int(1000 * self._beat_lag.value()),
            behind_ms=min(behind_ns // 1_000_000, 2**31),
        )
        self._status_seq += 1
        with contextlib.suppress(zenoh.ZError):
            self._status_pub.put(encode(msg))

    def _on_clock_sample(self, sample: ClockSample, previous_offset_ns: int) -> None:
        self.count("clock_syncs")
        self._clock_pub.publish(
            ClockOffset(
                t_ns=self.clock.now_ns(),
                role=self.role,
                host=socket.gethostname(),
                offset_ns=sample.offset_ns,
                previous_offset_ns=previous_offset_ns,
                rtt_ns=sample.rtt_ns,
                keys=sorted(self.published_keys),
            )
        )

    def _beat(self) -> None:
        due = time.monotonic() + HEARTBEAT_S
        while not self._stop.wait(max(0.0, due - time.monotonic())):
            now = time.monotonic()
            self._beat_lag.add(now - due, now)
            due = now + HEARTBEAT_S
            self.send_status()

    # --- data ---
    def serve(self, key: str, on_query: Callable[[zenoh.Query], None]) -> None:
        """Answer the queries on ``key`` (``on_query`` runs on zenoh's thread: keep it short);
        undeclared when the bus closes."""
        self._declared.append(self.session.declare_queryable(key, on_query))

    def publisher(self, stream: Stream[M], block: bool = True) -> Publisher[M]:
        """A publisher of ``stream``'s messages, on its data key ``bc/<session>/<role>/<stream>``."""
        return Publisher(self, self.keys.data(*stream), stream.type, block)

    def publisher_at(self, key: str, cls: type[M], block: bool = True) -> Publisher[M]:
        """A publisher on any key of this session (the launcher's control key)."""
        return Publisher(self, key, cls, block)

    def inbox(
        self, *streams: Stream[Any], bound: int | None = None, when_full: Literal["block", "drop"] = "block"
    ) -> Inbox[Any]:
        """One :class:`Inbox` that every message of ``streams`` goes into, in arrival order."""
        inbox: Inbox[Any] = Inbox(bound, when_full)
        for stream in streams:
            self.subscribe_key_many(self.keys.data(*stream), stream.type, inbox.put_many)
        return inbox

    def subscribe(self, stream: Stream[M], handler: Callable[[M], None]) -> None:
        """Call ``handler`` with each valid message of ``stream`` in this session (on zenoh's
        thread: keep it short); rejected messages as :meth:`subscribe_key`."""
        self.subscribe_key(self.keys.data(*stream), stream.type, handler)

    def subscribe_key(self, key: str, cls: type[M], handler: Callable[[M], None]) -> None:
        """Call ``handler`` with each valid message on ``key`` (a control key, or any key
        expression), decoded as ``cls`` (on zenoh's thread: keep it short).

        Rejected, counted and logged instead: a payload that is not a ``cls``
        (``rejected:<key>``), one with a value outside its bounds or impossible
        (``rejected_out_of_range:<key>``), one stamped far ahead of this role's session clock
        (``rejected_future:<key>``, see :data:`runtime.messages.MAX_AHEAD_NS`)."""

        def each(msgs: list[M]) -> None:
            for msg in msgs:
                try:
                    handler(msg)
                except Exception:
                    self.count(f"handler_errors:{key}")
                    log.exception("%s: handler for %s failed", self.role, key)

        self.subscribe_key_many(key, cls, each)

    def subscribe_key_many(self, key: str, cls: type[M], handler: Callable[[list[M]], None]) -> None:
        """:meth:`subscribe_key`, with ``handler`` called once per zenoh sample with the valid
        messages it carries (a batch, :func:`runtime.messages.encode_batch`), in order."""

        def on_sample(sample: zenoh.Sample) -> None:
            key_expr = sample.key_expr
            now_ns = self.clock.now_ns()
            good: list[M] = []
            for payload in split_batch(sample.payload.to_bytes()):
                try:
                    msg = decode(payload, cls)
                except MessageError as err:
                    kind = "rejected_out_of_range" if isinstance(err, OutOfRange) else "rejected"
                    self.fault(f"{kind}:{key}", f"{self.role}: rejected a message on {key_expr}: {err}")
                    continue
                ahead = ahead_of_clock(msg, now_ns, self.clock.time_scale)
                if ahead is not None:
                    self.fault(f"rejected_future:{key}", f"{self.role}: rejected on {key_expr}: {ahead}")
                    continue
                good.append(msg)
            if not good:
                return
            self.count(f"received:{key}", len(good))
            try:
                handler(good)
            except Exception:
                self.count(f"handler_errors:{key}")
                log.exception("%s: handler for %s failed", self.role, key)

        self._declared.append(self.session.declare_subscriber(key, on_sample))

    def subscribe_raw(self, key: str, handler: Callable[[str, bytes], None]) -> None:
        """Call ``handler(key, payload)`` for every message under ``key`` (a key expression),
        undecoded; a batch (:func:`runtime.messages.encode_batch`) gives one call per message."""

        def on_sample(sample: zenoh.Sample) -> None:
            key_expr = str(sample.key_expr)
            for payload in split_batch(sample.payload.to_bytes()):
                handler(key_expr, payload)

        self._declared.append(self.session.declare_subscriber(key, on_sample))

    def subscribe_raw_many(self, key: str, handler: Callable[[str, list[bytes]], None]) -> None:
        """:meth:`subscribe_raw`, with one call ``handler(key, payloads)`` per zenoh sample."""

        def on_sample(sample: zenoh.Sample) -> None:
            handler(str(sample.key_expr), split_batch(sample.payload.to_bytes()))

        self._declared.append(self.session.declare_subscriber(key, on_sample))

    def subscribe_ring(self, key: str, capacity: int) -> Any:
        """A subscriber whose samples zenoh keeps in a ring of ``capacity`` (the oldest dropped
        when full) until they are taken with its ``try_recv()``: no Python runs per sample on
        zenoh's thread. For a consumer that may fall behind and must never push back (a viewer)."""
        sub = self.session.declare_subscriber(key, zenoh.handlers.RingChannel(capacity))
        self._declared.append(sub)
        return sub

    def undeclare(self, declared: Any) -> None:
        """Undeclare a subscriber (or queryable) of this bus before the bus closes."""
        with contextlib.suppress(ValueError):
            self._declared.remove(declared)
        with contextlib.suppress(zenoh.ZError):
            declared.undeclare()

    def wait_for_role(self, role: str, timeout_s: float) -> bool:
        """Wait until ``role``'s liveliness token is seen."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            replies = list(self.session.liveliness().get(self.keys.alive(role), timeout=0.5))
            if any(r.ok is not None for r in replies):
                return True
            time.sleep(0.05)
        return False
