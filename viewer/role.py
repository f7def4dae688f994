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

The viewer never slows the session: zenoh's callback only queues, into a bounded queue that
drops what does not fit (counted as ``dropped``); a client too slow for the stream loses
messages in the server's own per-client queue, never the session's.
"""

from __future__ import annotations

import json
import logging
import time
from typing import Any

import foxglove
from foxglove import Schema
from foxglove.websocket import Capability

from runtime.bus import Bus, Inbox
from runtime.experimenter import request
from runtime.keys import STREAM_TYPES
from runtime.messages import (
    MESSAGE_TYPES,
    ExperimenterReply,
    ExperimenterRequest,
    MessageError,
    decode,
    encode,
    json_schema_bytes,
)
from runtime.role import RoleContext
from runtime.scene import SCENE_SCHEMAS, SceneBuilder, encode_scene, schema_bytes

log = logging.getLogger(__name__)

#: Samples queued between zenoh's callback and the server (a few seconds of a session's traffic).
INBOX_SIZE = 20_000
#: What the scene is made from (decoded; every other sample is forwarded as its bytes).
SCENE_INPUTS = frozenset(
    {"ScreenGaze", "RigidBodyPose", "RobotTip", "IntentPrediction", "GameState", "GameEvent", "SessionEvent"}
)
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
    """Forwards the session's samples to the server's channels; makes the scene."""

    def __init__(self, ctx: RoleContext, context: foxglove.Context, raw: bool) -> None:
        self.ctx, self.context, self.raw = ctx, context, raw
        self.scene = SceneBuilder.for_config(ctx.config)
        self.prefix = ctx.keys.prefix + "/"
        self.channels: dict[str, foxglove.Channel] = {}
        self.counts: dict[str, int] = {}

    def channel(self, topic: str, schema_name: str, schema: bytes) -> foxglove.Channel:
        ch = self.channels.get(topic)
        if ch is None:
            ch = self.channels[topic] = foxglove.Channel(
                topic,
                schema=Schema(name=schema_name, encoding="jsonschema", data=schema),
                message_encoding="json",
                context=self.context,
            )
        return ch

    def forward(self, key: str, payload: bytes, recv_ns: int) -> None:
        parts = key[len(self.prefix) :].split("/") if key.startswith(self.prefix) else []
        type_name = STREAM_TYPES.get((parts[0], parts[1])) if len(parts) == 2 else None
        if type_name is None:
            self._count("unknown_key")
            return
        cls = MESSAGE_TYPES[type_name]
        if self.raw:
            self.channel(key, f"blockcopy.{type_name}", json_schema_bytes(cls)).log(payload, log_time=recv_ns)
        if type_name not in SCENE_INPUTS:
            return
        try:
            msg = decode(payload, cls)
        except MessageError:
            self._count("malformed")
            return
        for topic, scene_msg in self.scene.observe(msg):
            name = SCENE_SCHEMAS[topic]
            self.channel(topic, name, schema_bytes(name)).log(encode_scene(scene_msg), log_time=recv_ns)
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


def main(ctx: RoleContext) -> int:
    cfg = ctx.config.roles.viewer
    assert cfg is not None
    # Bounded, dropping the oldest: a viewer that falls behind loses view, never the session's time.
    inbox: Inbox[tuple[str, bytes, int]] = Inbox(bound=INBOX_SIZE, when_full="drop")
    context = foxglove.Context()
    view = LiveView(ctx, context, cfg.raw)
    with ctx.open_bus() as bus:

        def serve(port: int) -> Any:
            return foxglove.start_server(
                name=f"blockcopy {ctx.info.session_id}",
                host=cfg.host,
                port=port,
                capabilities=[Capability.Services, Capability.Time],
                supported_encodings=["json"],
                services=services(bus, ctx.keys.request),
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
            clock = ctx.clock
            bus.subscribe_raw(ctx.keys.all_data, lambda k, p: inbox.put((k, p, clock.now_ns())))
            bus.set_state("ready", url)
            next_time = 0.0
            for batch in inbox.batches(ctx.stop, timeout_s=TIME_PERIOD_S, limit=512):
                for key, payload, recv_ns in batch:
                    view.forward(key, payload, recv_ns)
                if time.monotonic() >= next_time:
                    server.broadcast_time(max(0, clock.now_ns()))
                    next_time = time.monotonic() + TIME_PERIOD_S
                bus.set_counts({**view.counts, "dropped": inbox.dropped})
        finally:
            server.stop()
    log.info("viewer: %s", view.counts)
    return 0
