"""The live view: the session served over Foxglove's WebSocket protocol, with the experimenter's
controls as services.

It serves the channels a recording has, as they arrive: the scene channels
(:mod:`runtime.scene`: ``/scene/update``, ``/scene/transforms``, ``/scene/intent`` at 10 Hz of
session time, ``/scene/events`` as they happen), the ones the recorder writes, while a trial
records, and, with ``roles.viewer.raw`` (the default), every data key of the session in its
``blockcopy.<Message>`` JSON schema. Times are session times, as in the recordings, and the
server's clock is the session clock (``Time`` capability). The server is Foxglove's own (the
``foxglove-sdk`` package), bound to ``roles.viewer.host`` (loopback by default) and ``port``.

Services for Foxglove's Service Call panel (request ``{"text": "..."}``, JSON): ``/blockcopy/pause``,
``/resume``, ``/redo``, ``/abort``, ``/annotate`` and ``/status``, forwarded to the launcher as
:class:`runtime.messages.ExperimenterRequest` (:mod:`runtime.experimenter`), naming the client.

The viewer never slows the session and costs it little: it makes no scene of its own (the
recorder's, made once, comes on ``@scene/<name>``), takes in a raw data key only while a client
subscribes to it, and runs nothing on zenoh's thread. Zenoh keeps each subscription's samples in a
ring that drops its oldest when the viewer falls behind, and a client too slow for a stream loses
messages in the server's own per-client queue.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Callable
from functools import partial
from typing import Any

import foxglove
from foxglove import Schema
from foxglove.websocket import Capability, ServerListener

from runtime.bus import Bus
from runtime.experimenter import request
from runtime.keys import STREAM_TYPES, SessionKeys
from runtime.messages import (
    MESSAGE_TYPES,
    ExperimenterReply,
    ExperimenterRequest,
    encode,
    json_schema_bytes,
    split_batch,
)
from runtime.role import RoleContext
from runtime.scene import LIVE_LOG_TIME, SCENE_SCHEMAS, schema_bytes

log = logging.getLogger(__name__)

#: Samples zenoh keeps per subscription for the viewer (seconds of a stream at its rate).
RING_SIZE = 2_000
#: How long the main loop sleeps when nothing has come (real seconds).
POLL_S = 0.01
#: The experimenter's services, by name: the request each makes.
SERVICES = ("pause", "resume", "redo", "abort", "annotate", "status")
SERVICE_PREFIX = "/blockcopy/"
#: How often the server's clock is sent to the clients (real seconds).
TIME_PERIOD_S = 0.1

_TEXT_REQUEST = {
    "title": "blockcopy.ControlRequest",
    "type": "object",
    "properties": {"text": {"type": "string", "description": "an annotation, or why (recorded)"}},
}


def _schema(name: str, body: dict[str, Any]) -> Schema:
    return Schema(name=name, encoding="jsonschema", data=json.dumps(body).encode())


class LiveView:
    """Forwards the session's samples to the server's channels.

    The scene comes made: the recorder publishes every scene message it writes on
    ``@scene/<name>`` with its log time (:class:`recorder.role.LiveScene`), so the view shows the
    recording's own scene, made once, and takes in nothing at the data's rates unless a client
    subscribes to a raw channel, whose samples then go to the server as they are (stamped with
    when the view took them in).
    """

    def __init__(self, ctx: RoleContext, context: foxglove.Context) -> None:
        self.ctx, self.context = ctx, context
        self.prefix = ctx.keys.prefix + "/"
        self.scene_prefix = ctx.keys.all_scene.removesuffix("*")
        self.channels: dict[str, foxglove.Channel] = {}
        self.counts: dict[str, int] = {}
        self._raw: dict[str, Any] = {}  # data key: its channel (None: not a stream of the session)

    def channel(self, topic: str, schema_name: str, schema: Callable[[], bytes]) -> Any:
        """The server's channel for ``topic`` (its ``BaseChannel``: logging bytes, no Python
        wrapper in between), made with ``schema()`` the first time."""
        ch = self.channels.get(topic)
        if ch is None:
            ch = self.channels[topic] = foxglove.Channel(
                topic,
                schema=Schema(name=schema_name, encoding="jsonschema", data=schema()),
                message_encoding="json",
                context=self.context,
            )
        return ch.base

    def advertise(self, raw: bool) -> None:
        """The scene's channels, and with ``raw`` a channel for every data key of the session:
        clients see them all from the start, and subscribe."""
        for topic, name in SCENE_SCHEMAS.items():
            self.channel(topic, name, partial(schema_bytes, name))
        if not raw:
            return
        for (role, stream), type_name in STREAM_TYPES.items():
            cls = MESSAGE_TYPES[type_name]
            self.channel(
                self.ctx.keys.data(role, stream), f"blockcopy.{type_name}", partial(json_schema_bytes, cls)
            )

    def _raw_channel(self, key: str) -> Any:
        """The server's channel of a data key of the session (None: not one of its streams)."""
        parts = key[len(self.prefix) :].split("/") if key.startswith(self.prefix) else []
        type_name = STREAM_TYPES.get((parts[0], parts[1])) if len(parts) == 2 else None
        if type_name is None:
            return None
        cls = MESSAGE_TYPES[type_name]
        return self.channel(key, f"blockcopy.{type_name}", partial(json_schema_bytes, cls))

    def forward(self, key: str, payload: bytes, attachment: bytes | None, recv_ns: int) -> None:
        try:
            raw = self._raw[key]
        except KeyError:
            if key.startswith(self.scene_prefix):
                self._scene(key, payload, attachment)
                return
            raw = self._raw[key] = self._raw_channel(key)
        if raw is None:
            self._count("unknown_key")
        else:
            raw.log(payload, recv_ns)

    def _scene(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        topic = SessionKeys.scene_topic(key)
        name = SCENE_SCHEMAS.get(topic)
        if name is None or attachment is None or len(attachment) != LIVE_LOG_TIME.size:
            self._count("malformed_scene")
            return
        (log_ns,) = LIVE_LOG_TIME.unpack(attachment)
        self.channel(topic, name, partial(schema_bytes, name)).log(payload, max(0, log_ns))
        self._count(f"sent:{topic}")

    def _count(self, name: str) -> None:
        self.counts[name] = self.counts.get(name, 0) + 1


def services(bus: Bus, request_key: str) -> list[foxglove.Service]:
    """The experimenter's controls as Foxglove services, each forwarded to the launcher."""

    def handler_for(command: str) -> Any:
        def handle(call: foxglove.ServiceRequest) -> bytes:
            text = ""
            if call.payload:
                try:
                    body = json.loads(call.payload)
                except (ValueError, UnicodeDecodeError) as err:
                    raise ValueError(f"the request is not JSON: {err}") from err
                if not isinstance(body, dict) or not isinstance(body.get("text", ""), str):
                    raise ValueError('the request is {"text": "..."}')
                text = body.get("text", "")
            req = ExperimenterRequest(
                t_ns=0,
                command=command,  # type: ignore[arg-type]
                text=text[:4000],
                client=f"Foxglove client {call.client_id} (live view)",
            )
            reply = request(bus.session, request_key, req)
            if reply is None:
                reply = ExperimenterReply(t_ns=0, accepted=False, detail="the launcher did not answer")
            bus.count(f"service:{command}:{'accepted' if reply.accepted else 'refused'}")
            return encode(reply)

        return handle

    reply_schema = foxglove.MessageSchema(
        encoding="json",
        schema=Schema(
            name="blockcopy.ExperimenterReply",
            encoding="jsonschema",
            data=json_schema_bytes(ExperimenterReply),
        ),
    )
    request_schema = foxglove.MessageSchema(
        encoding="json", schema=_schema("blockcopy.ControlRequest", _TEXT_REQUEST)
    )
    return [
        foxglove.Service(
            f"{SERVICE_PREFIX}{command}",
            schema=foxglove.ServiceSchema(
                f"blockcopy.{command}", request=request_schema, response=reply_schema
            ),
            handler=handler_for(command),
        )
        for command in SERVICES
    ]


class Subscriptions(ServerListener):
    """The zenoh subscriptions of the view: the recorder's scene for the whole session (pinned), a
    raw channel's key while at least one client subscribes to it. Each keeps its samples in a ring
    in zenoh (:meth:`runtime.bus.Bus.subscribe_ring`), taken by :meth:`take` from the main loop:
    nothing of the viewer runs on zenoh's thread, and a viewer that falls behind loses its oldest
    samples, never the session's time.

    The server's listener calls (its thread) only note who subscribes to what; the zenoh
    subscriptions are declared and undeclared by :meth:`take`, on the main loop."""

    def __init__(self, bus: Bus) -> None:
        self.bus = bus
        self.pinned: set[str] = set()
        self._subs: dict[str, Any] = {}
        self._clients: dict[str, set[int]] = {}  # key: the ids of the clients subscribed to it
        self._lock = threading.Lock()

    def pin(self, key: str) -> None:
        """Take in ``key`` whether or not a client subscribes to it (the scene)."""
        self.pinned.add(key)
        self._sync()

    def _sync(self) -> None:
        """Declare the subscriptions wanted and not yet declared, undeclare the others."""
        with self._lock:
            wanted = self.pinned | {k for k, ids in self._clients.items() if ids}
        for key in wanted - self._subs.keys():
            self._subs[key] = self.bus.subscribe_ring(key, RING_SIZE)
            self.bus.count("subscriptions")
        for key in self._subs.keys() - wanted:
            self.bus.undeclare(self._subs.pop(key))
            self.bus.count("unsubscriptions")

    def take(self, limit: int) -> list[tuple[str, bytes, bytes | None]]:
        """Up to ``limit`` samples of each subscription, as ``(key, payload, attachment)``."""
        self._sync()
        out: list[tuple[str, bytes, bytes | None]] = []
        for sub in self._subs.values():
            for _ in range(limit):
                sample = sub.try_recv()
                if sample is None:
                    break
                attachment = sample.attachment
                key = str(sample.key_expr)
                extra = None if attachment is None else attachment.to_bytes()
                # a batch of samples (runtime.messages.encode_batch) goes out one by one
                out.extend((key, payload, extra) for payload in split_batch(sample.payload.to_bytes()))
        return out

    def on_subscribe(self, client: Any, channel: Any) -> None:  # the server's thread
        if channel.topic.startswith(self.bus.keys.prefix + "/"):
            with self._lock:
                self._clients.setdefault(channel.topic, set()).add(client.id)

    def on_unsubscribe(self, client: Any, channel: Any) -> None:  # also when a client leaves
        with self._lock:
            self._clients.get(channel.topic, set()).discard(client.id)


def main(ctx: RoleContext) -> int:
    cfg = ctx.config.roles.viewer
    assert cfg is not None
    context = foxglove.Context()
    view = LiveView(ctx, context)
    clock = ctx.clock
    with ctx.open_bus() as bus:
        subs = Subscriptions(bus)

        def serve(port: int) -> Any:
            return foxglove.start_server(
                name=f"blockcopy {ctx.info.session_id}",
                host=cfg.host,
                port=port,
                capabilities=[Capability.Services, Capability.Time],
                supported_encodings=["json"],
                services=services(bus, ctx.keys.request),
                server_listener=subs if cfg.raw else None,
                context=context,
                session_id=ctx.info.session_id,
            )

        try:
            server = serve(cfg.port)
        except RuntimeError as err:  # the port is taken (another live view?): a view all the same
            if cfg.port == 0:
                raise
            server = serve(0)
            bus.fault("port_taken", f"viewer: port {cfg.port}: {err}; serving on {server.port} instead")
        url = f"ws://{cfg.host}:{server.port}"
        log.info("live view on %s", url)
        try:
            view.advertise(cfg.raw)
            subs.pin(ctx.keys.all_scene)
            bus.set_state("ready", url)
            next_time = 0.0
            while not ctx.stop.is_set():
                batch = subs.take(512)
                now_ns = clock.now_ns()  # when taken in: within POLL_S of arriving
                for key, payload, attachment in batch:
                    view.forward(key, payload, attachment, now_ns)
                if time.monotonic() >= next_time:
                    server.broadcast_time(max(0, now_ns))
                    next_time = time.monotonic() + TIME_PERIOD_S
                bus.set_counts(view.counts)
                if not batch:
                    ctx.stop.wait(POLL_S)
        finally:
            server.stop()
    log.info("viewer: %s", view.counts)
    return 0
