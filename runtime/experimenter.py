"""The experimenter's controls: pause, resume and redo a trial, abort the session, annotate.

What a lab needs mid-session when a tracker fails or a participant needs a break. A request is a
zenoh query on ``bc/<session>/@request`` (:class:`runtime.messages.ExperimenterRequest`); the
launcher answers it (:class:`runtime.messages.ExperimenterReply`) from its main loop and records
every request it accepts on ``launcher/events``. With access control on (``bus.security.acl``)
only the users ``experimenter`` and ``viewer`` (the live view, :mod:`viewer.role`) may ask.

- ``pause`` / ``resume``: the launcher tells every role (``pause_trial`` / ``resume_trial``); the
  game holds (its state shows ``running: false``, it takes no trigger or button, the gripper's
  animation waits) and the simulated participant rests, then picks up from what the game shows.
  The trial's timeout does not run while it is paused.
- ``redo``: the trial ends (``abandon_trial``: its file moves to ``abandoned/``, which study
  readers skip) and starts again from the start, with the same seed, into a new file.
- ``abort``: the session stops; the trial's file is closed as it stands.
- ``annotate``: free text, time-stamped, on ``launcher/events``.

:func:`request` is the client side, used by ``blockcopy control`` and the live view.
"""

from __future__ import annotations

import logging
import queue
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh

from runtime.messages import (
    ExperimenterReply,
    ExperimenterRequest,
    MessageError,
    SessionEventKind,
    decode,
    encode,
)

log = logging.getLogger(__name__)

#: How long a client waits for the launcher's answer (it answers from its main loop, which on a
#: loaded machine may be late by a second or two).
REPLY_TIMEOUT_S = 10.0


class RedoTrial(Exception):
    """Raised from the launcher's wait: the running trial is to end and start again."""


class SessionAborted(Exception):
    """Raised from the launcher's wait: the experimenter ended the session."""


@dataclass
class _Asked:
    request: ExperimenterRequest | None  # None: the payload was not a request
    query: Any  # zenoh.Query, held until it is answered
    problem: str = ""


class ExperimenterDesk:
    """The launcher's side: queues the queries zenoh's thread delivers; the main loop answers
    them (:meth:`serve`), so every change of the session happens on the launcher's own thread.

    ``send(command)`` publishes a :class:`runtime.messages.SessionControl` for the running trial;
    ``record(kind, detail)`` publishes a session event; ``now`` is the monotonic clock.
    """

    def __init__(
        self,
        send: Callable[[str], None],
        record: Callable[[SessionEventKind, str], None],
        now: Callable[[], float],
    ) -> None:
        self._send, self._record, self._now = send, record, now
        self._asked: queue.SimpleQueue[_Asked] = queue.SimpleQueue()
        #: The running trial's index; None between trials (pause and redo are refused then).
        self.trial: int | None = None
        self.paused = False
        #: When the trial last went on (monotonic): its start, or its latest resume. While it is
        #: paused, the time of the latest :meth:`serve`: the trial's timeout counts from here.
        self.running_since = now()
        self._paused_at: float | None = None  # monotonic
        self._paused_before_s = 0.0  # the running trial's earlier pauses, in real seconds
        self.counts: dict[str, int] = {}
        self.stopping = False  # aborted: every later request is refused

    def on_query(self, query: zenoh.Query) -> None:
        """The queryable's callback (zenoh's thread): only decode and queue."""
        payload = query.payload.to_bytes() if query.payload is not None else b""
        try:
            self._asked.put(_Asked(decode(payload, ExperimenterRequest), query))
        except MessageError as err:
            self._asked.put(_Asked(None, query, str(err)))

    def start_trial(self, index: int) -> None:
        self.trial, self.paused, self.running_since = index, False, self._now()
        self._paused_at, self._paused_before_s = None, 0.0

    def end_trial(self) -> None:
        self.trial, self.paused = None, False

    def paused_s(self) -> float:
        """How long the running trial has been paused, in real seconds (the pause going on too):
        a trial bound by ``session.duration_s`` runs that much longer."""
        ongoing = self._now() - self._paused_at if self._paused_at is not None else 0.0
        return self._paused_before_s + ongoing

    def progress_since(self, since: float) -> float:
        """A wait's last progress, counting a paused trial as progressing (its timeout waits)."""
        if self.paused:
            self.running_since = self._now()
        return max(since, self.running_since)

    def serve(self) -> None:
        """Answer every queued request; raise :class:`RedoTrial` or :class:`SessionAborted`
        (after answering) when one asks for that."""
        while True:
            try:
                asked = self._asked.get_nowait()
            except queue.Empty:
                return
            if asked.request is None:
                self._count("malformed")
                log.warning("experimenter: a request that is not one: %s", asked.problem)
                self._answer(asked, ExperimenterReply(t_ns=0, accepted=False, detail=asked.problem))
                continue
            reply, then = self._decide(asked.request)
            self._count(f"{asked.request.command}:{'accepted' if reply.accepted else 'refused'}")
            self._answer(asked, reply)
            if then is not None:
                raise then

    def _decide(self, r: ExperimenterRequest) -> tuple[ExperimenterReply, Exception | None]:
        who = r.client or "unnamed client"
        said = f"{who}: {r.text}" if r.text else who
        trial = self.trial

        def answer(accepted: bool, detail: str) -> ExperimenterReply:
            return ExperimenterReply(
                t_ns=0, accepted=accepted, detail=detail, trial=-1 if self.trial is None else self.trial,
                paused=self.paused,
            )  # fmt: skip

        if self.stopping:
            return answer(False, "the session is stopping"), None
        if r.command == "status":
            state = (
                "no trial runs" if trial is None else f"trial {trial} {'paused' if self.paused else 'runs'}"
            )
            return answer(True, state), None
        if r.command == "annotate":
            if not r.text.strip():
                return answer(False, "an annotation needs text"), None
            self._record("annotation", said)
            return answer(True, "recorded"), None
        if r.command == "abort":
            self.stopping = True
            self._record("aborted", said)
            log.warning("the experimenter aborted the session (%s)", said)
            return answer(True, "the session stops"), SessionAborted(said)
        if trial is None:
            return answer(False, f"no trial is running: cannot {r.command}"), None
        if r.command == "pause":
            if self.paused:
                return answer(False, f"trial {trial} is already paused"), None
            self._record("paused", said)
            self._send("pause_trial")
            self.paused, self._paused_at = True, self._now()
            return answer(True, f"trial {trial} paused"), None
        if r.command == "resume":
            if not self.paused:
                return answer(False, f"trial {trial} is not paused"), None
            self._record("resumed", said)
            self._send("resume_trial")
            now = self._now()
            if self._paused_at is not None:
                self._paused_before_s += now - self._paused_at
            self.paused, self.running_since, self._paused_at = False, now, None
            return answer(True, f"trial {trial} resumed"), None
        # redo
        self._record("trial_redo", said)
        log.warning("the experimenter redoes trial %d (%s)", trial, said)
        reply = answer(True, f"trial {trial} ends and starts again")
        return reply, RedoTrial(said)

    def _answer(self, asked: _Asked, reply: ExperimenterReply) -> None:
        try:
            with asked.query as query:
                query.reply(query.key_expr, encode(reply))
        except zenoh.ZError as err:  # the client gave up waiting: the request still stands
            log.warning("experimenter: could not answer a request: %s", err)

    def _count(self, name: str) -> None:
        self.counts[name] = self.counts.get(name, 0) + 1


def request(
    session: zenoh.Session, key: str, req: ExperimenterRequest, timeout_s: float = REPLY_TIMEOUT_S
) -> ExperimenterReply | None:
    """Ask the launcher; its reply, or None when nobody answered within ``timeout_s``."""
    for reply in session.get(key, payload=encode(req), timeout=timeout_s):
        if reply.ok is None:
            err = reply.err
            detail = err.payload.to_string() if err is not None else "an error reply"
            return ExperimenterReply(t_ns=0, accepted=False, detail=f"refused by the bus: {detail}")
        try:
            return decode(reply.ok.payload.to_bytes(), ExperimenterReply)
        except MessageError as err:
            return ExperimenterReply(t_ns=0, accepted=False, detail=f"an answer that is not one: {err}")
    return None
