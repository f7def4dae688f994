"""The live view: the session served over Foxglove's WebSocket protocol, with the experimenter's
controls as services.

It serves the channels a recording has, as they arrive: the scene channels
(:mod:`runtime.scene`: ``/scene/update``, ``/scene/transforms``, ``/scene/intent`` at 10 Hz of
session time, ``/scene/events`` as they happen) and, with ``roles.viewer.raw`` (the default),
every data key of the session in its ``blockcopy.<Message>`` JSON schema. Times are session
times, as in the recordings, and the server's clock is the session clock (``Time`` capability).
The server is Foxglove's own (the ``foxglove-sdk`` package), bound to ``roles.viewer.host``
(loopback by default) and ``port``.

Services for Foxglove's Service Call panel (request ``{"text": "..."}``, JSON): ``/blockcopy/pause``,
``/resume``, ``/redo``, ``/abort``, ``/annotate`` and ``/status``, forwarded to the launcher as
:class:`runtime.messages.ExperimenterRequest` (:mod:`runtime.experimenter`), naming the client.

The viewer never slows the session: zenoh keeps each stream's samples in a ring that drops its
oldest when the viewer falls behind (no Python runs per sample on zenoh's thread), and a client
too slow for the stream loses messages in the server's own per-client queue. It takes in the
streams the scene is made from, and any other data key only once a client subscribes to it.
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
import msgspec
from foxglove import Schema
from foxglove.websocket import Capability, ServerListener

from runtime.bus import Bus
from runtime.experimenter import request
from runtime.keys import STREAM_TYPES
from runtime.messages import (
    MESSAGE_TYPES,
    ExperimenterReply,
    ExperimenterRequest,
    Message,
    MessageError,
    decode,
    encode,
    json_schema_bytes,
)
from runtime.role import RoleContext
from runtime.scene import SCENE_SCHEMAS, SceneBuilder, encode_scene, schema_bytes
from runtime.streams import (
    FUSION_GAZE,
    GAME_EVENTS,
    GAME_ROBOT,
    GAME_STATE,
    INTENT_PICK,
    INTENT_PLACE,
    LAUNCHER_EVENTS,
    OPTITRACK_POSE,
)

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


class _Stamp(msgspec.Struct):
    """Only the time of a message (the rest of its JSON is skipped, not decoded)."""

    t_ns: int


_stamp = msgspec.json.Decoder(_Stamp)
#: Scene inputs of which the scene needs only the newest at each update: kept as their payload and
#: decoded when a game state makes an update (10 Hz), not at their own rate (75-120 Hz).
LATEST_ONLY = frozenset({"ScreenGaze", "RigidBodyPose", "RobotTip", "IntentPrediction"})


class LiveView:
    """Forwards the session's samples to the server's channels; makes the scene.

    Per sample it does only what the view needs: a raw channel's payload goes to the server as
    it is (the server drops it when no client subscribes); gaze, pose, robot and intent samples
    are kept as payloads and decoded only when a game state makes the next scene update, whose
    state is decoded then too (its time is read without decoding the rest). The scene is the one
    the recordings have, from the newest of each input at each update.
    """

    def __init__(self, ctx: RoleContext, context: foxglove.Context, raw: bool) -> None:
        self.ctx, self.context, self.raw = ctx, context, raw
        self.scene = SceneBuilder.for_config(ctx.config)
        self.prefix = ctx.keys.prefix + "/"
        self.channels: dict[str, foxglove.Channel] = {}
        self.counts: dict[str, int] = {}
        self._kinds: dict[str, tuple[str, type[Message]] | None] = {}
        self._latest: dict[str, tuple[str, bytes]] = {}  # key: (type name, payload)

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

    def advertise(self) -> None:
        """A channel for every data key of the session (clients see them all, and subscribe)."""
        for (role, stream), type_name in STREAM_TYPES.items():
            cls = MESSAGE_TYPES[type_name]
            self.channel(
                self.ctx.keys.data(role, stream), f"blockcopy.{type_name}", partial(json_schema_bytes, cls)
            )

    def _kind(self, key: str) -> tuple[str, type[Message]] | None:
        parts = key[len(self.prefix) :].split("/") if key.startswith(self.prefix) else []
        type_name = STREAM_TYPES.get((parts[0], parts[1])) if len(parts) == 2 else None
        return None if type_name is None else (type_name, MESSAGE_TYPES[type_name])

    def forward(self, key: str, payload: bytes, recv_ns: int) -> None:
        if key not in self._kinds:
            self._kinds[key] = self._kind(key)
        kind = self._kinds[key]
        if kind is None:
            self._count("unknown_key")
            return
        type_name, cls = kind
        if self.raw:
            self.channel(key, f"blockcopy.{type_name}", partial(json_schema_bytes, cls)).log(payload, recv_ns)
        if type_name in LATEST_ONLY:
            self._latest[key] = (type_name, payload)
        elif type_name == "GameState":
            try:
                due = self.scene.due(_stamp.decode(payload).t_ns)
            except (msgspec.DecodeError, msgspec.ValidationError):
                self._count("malformed")
                return
            if due:
                for name, latest in self._latest.values():
                    self._observe(latest, MESSAGE_TYPES[name], recv_ns)
                self._latest.clear()
                self._observe(payload, cls, recv_ns)
        elif type_name in ("GameEvent", "SessionEvent"):
            self._observe(payload, cls, recv_ns)

    def _observe(self, payload: bytes, cls: type[Message], recv_ns: int) -> None:
        try:
            msg = decode(payload, cls)
        except MessageError:
            self._count("malformed")
            return
        for topic, scene_msg in self.scene.observe(msg):
            name = SCENE_SCHEMAS[topic]
            self.channel(topic, name, partial(schema_bytes, name)).log(encode_scene(scene_msg), recv_ns)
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


#: The streams the scene is made from: always taken in. Every other data key is taken in only
#: once a client subscribes to its channel (each sample costs the viewer tens of microseconds).
SCENE_STREAMS = (
    FUSION_GAZE,
    OPTITRACK_POSE,
    GAME_STATE,
    GAME_EVENTS,
    GAME_ROBOT,
    INTENT_PICK,
    INTENT_PLACE,
    LAUNCHER_EVENTS,
)


class Subscriptions(ServerListener):
    """The zenoh subscriptions of the view: the scene's streams from the start, a raw channel's
    key from the first client's subscription to it on (kept until the session ends). Each keeps
    its samples in a ring in zenoh (:meth:`runtime.bus.Bus.subscribe_ring`), taken by
    :meth:`take` from the main loop: nothing of the viewer runs on zenoh's thread, and a viewer
    that falls behind loses its oldest samples, never the session's time."""

    def __init__(self, bus: Bus) -> None:
        self.bus = bus
        self.keys: set[str] = set()
        self._subs: list[Any] = []
        self._lock = threading.Lock()

    def want(self, key: str) -> None:
        with self._lock:
            if key in self.keys:
                return
            self.keys.add(key)
            self._subs.append(self.bus.subscribe_ring(key, RING_SIZE))
        self.bus.count("subscriptions")

    def take(self, limit: int) -> list[tuple[str, bytes]]:
        """Up to ``limit`` samples of each subscription, as ``(key, payload)``."""
        with self._lock:
            subs = list(self._subs)
        out = []
        for sub in subs:
            for _ in range(limit):
                sample = sub.try_recv()
                if sample is None:
                    break
                out.append((str(sample.key_expr), sample.payload.to_bytes()))
        return out

    def on_subscribe(self, client: Any, channel: Any) -> None:  # the server's thread
        if channel.topic.startswith(self.bus.keys.prefix + "/"):
            self.want(channel.topic)

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        pass


def main(ctx: RoleContext) -> int:
    cfg = ctx.config.roles.viewer
    assert cfg is not None
    context = foxglove.Context()
    view = LiveView(ctx, context, cfg.raw)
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
            if cfg.raw:
                view.advertise()  # every channel of the session, to subscribe to
            for stream in SCENE_STREAMS:
                subs.want(ctx.keys.data(*stream))
            bus.set_state("ready", url)
            next_time = 0.0
            while not ctx.stop.is_set():
                batch = subs.take(512)
                now_ns = clock.now_ns()  # when taken in: within POLL_S of arriving
                for key, payload in batch:
                    view.forward(key, payload, now_ns)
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
