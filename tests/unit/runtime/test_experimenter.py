"""The launcher's desk for the experimenter's requests, over a real zenoh session on loopback:
what it accepts when, what it sends and records, and what it refuses."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest
import zenoh

from runtime.bus import zenoh_config
from runtime.experimenter import ExperimenterDesk, RedoTrial, SessionAborted, request
from runtime.launcher import free_port
from runtime.messages import ExperimenterCommand, ExperimenterReply, ExperimenterRequest, decode

KEY = "bc/test/@request"


class Desk:
    """A desk on its own zenoh session, with what it sent and recorded."""

    def __init__(self, session: zenoh.Session) -> None:
        self.sent: list[str] = []
        self.recorded: list[tuple[str, str]] = []
        self.now = 100.0
        self.desk = ExperimenterDesk(
            self.sent.append, lambda kind, detail: self.recorded.append((kind, detail)), lambda: self.now
        )
        self.queryable = session.declare_queryable(KEY, self.desk.on_query)
        self.session = session

    def ask(self, command: ExperimenterCommand, text: str = "", payload: bytes | None = None) -> tuple[
        ExperimenterReply | None, Exception | None
    ]:  # fmt: skip
        """Ask from another thread while this one serves, as the launcher's main loop does."""
        answer: list[ExperimenterReply | None] = []
        req = ExperimenterRequest(t_ns=0, command=command, text=text, client="tester")

        def client() -> None:
            if payload is None:
                answer.append(request(self.session, KEY, req, timeout_s=5.0))
            else:
                replies = list(self.session.get(KEY, payload=payload, timeout=5.0))
                answer.append(
                    decode(replies[0].ok.payload.to_bytes(), ExperimenterReply) if replies else None
                )

        t = threading.Thread(target=client)
        t.start()
        raised: Exception | None = None
        deadline = time.monotonic() + 5.0
        while t.is_alive() and time.monotonic() < deadline:
            try:
                self.desk.serve()
            except (RedoTrial, SessionAborted) as err:
                raised = err
            time.sleep(0.005)
        t.join()
        return answer[0], raised


@pytest.fixture
def desk() -> Iterator[Desk]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with zenoh.open(zenoh_config("peer", [endpoint], [])) as session:
        d = Desk(session)
        yield d
        d.queryable.undeclare()


def test_pause_and_resume_only_while_a_trial_runs(desk: Desk) -> None:
    reply, _ = desk.ask("pause")
    assert reply is not None and not reply.accepted and "no trial is running" in reply.detail
    assert desk.sent == [] and desk.recorded == []
    desk.desk.start_trial(2)
    reply, _ = desk.ask("pause", "a break")
    assert reply is not None and reply.accepted and reply.paused and reply.trial == 2
    assert desk.ask("pause")[0] == ExperimenterReply(
        t_ns=0, accepted=False, detail="trial 2 is already paused", trial=2, paused=True
    )
    desk.now = 160.0
    reply, _ = desk.ask("resume")
    assert reply is not None and reply.accepted and not reply.paused
    assert desk.sent == ["pause_trial", "resume_trial"]
    assert desk.recorded == [("paused", "tester: a break"), ("resumed", "tester")]
    assert desk.desk.counts == {"pause:refused": 2, "pause:accepted": 1, "resume:accepted": 1}


def test_a_paused_trial_does_not_time_out(desk: Desk) -> None:
    desk.desk.start_trial(0)
    assert desk.desk.progress_since(50.0) == 100.0  # its start
    desk.ask("pause")
    desk.now = 400.0
    assert desk.desk.progress_since(50.0) == 400.0  # while paused, always now
    desk.ask("resume")
    desk.now = 500.0
    assert desk.desk.progress_since(450.0) == 450.0  # after, the wait's own progress counts again


def test_the_pauses_of_a_trial_are_added_up(desk: Desk) -> None:
    """What lengthens a trial bound by ``session.duration_s``: its pauses, the one going on too."""
    desk.desk.start_trial(0)
    desk.now = 110.0
    desk.ask("pause")
    desk.now = 140.0
    assert desk.desk.paused_s() == 30.0
    desk.ask("resume")
    desk.now = 200.0
    desk.ask("pause")
    desk.now = 205.0
    desk.ask("resume")
    desk.now = 300.0
    assert desk.desk.paused_s() == 35.0
    desk.desk.start_trial(1)  # a new trial starts from nothing
    assert desk.desk.paused_s() == 0.0


def test_redo_and_abort_answer_first_then_raise(desk: Desk) -> None:
    desk.desk.start_trial(1)
    reply, raised = desk.ask("redo", "lost the robot")
    assert reply is not None and reply.accepted and isinstance(raised, RedoTrial)
    assert desk.recorded[-1] == ("trial_redo", "tester: lost the robot")
    desk.desk.end_trial()
    reply, raised = desk.ask("redo")
    assert reply is not None and not reply.accepted and raised is None  # between trials
    reply, raised = desk.ask("abort", "tracker failed")
    assert reply is not None and reply.accepted and isinstance(raised, SessionAborted)
    reply, raised = desk.ask("annotate", "too late")
    assert reply is not None and not reply.accepted and reply.detail == "the session is stopping"


def test_annotations_need_text_and_a_bad_request_is_refused_and_counted(desk: Desk) -> None:
    reply, _ = desk.ask("annotate", "  ")
    assert reply is not None and not reply.accepted and desk.recorded == []
    reply, _ = desk.ask("annotate", "the participant sneezed")
    assert (
        reply is not None
        and reply.accepted
        and desk.recorded == [("annotation", "tester: the participant sneezed")]
    )
    reply, _ = desk.ask("status", payload=b'{"command": "explode"}')
    assert reply is not None and not reply.accepted and "ExperimenterRequest" in reply.detail
    reply, _ = desk.ask("status", payload=b"\xff not json")
    assert reply is not None and not reply.accepted
    assert desk.desk.counts["malformed"] == 2
    reply, _ = desk.ask("status")
    assert reply is not None and reply.accepted and reply.detail == "no trial runs"
