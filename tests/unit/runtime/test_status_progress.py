"""The launcher's board names what stopped making progress, for the trial timeout's message."""

from __future__ import annotations

from runtime.messages import RoleStatus
from runtime.status import StatusBoard


def status(role: str, sent: int) -> RoleStatus:
    counters = {f"sent:bc/s/{role}/data": sent, f"sent:bc/s/{role}/clock": 7 * sent + 1}
    return RoleStatus(t_ns=0, role=role, pid=1, state="running", counters=counters)


def test_a_role_whose_sent_counters_stand_still_is_named_stalled() -> None:
    board = StatusBoard(roles=["game", "participant"], trials=1)
    board.update_status(status("participant", 5), now=100.0)
    board.update_status(status("game", 10), now=100.0)
    for t in range(101, 161):
        board.update_status(status("game", 10 + t), now=float(t))
        board.update_status(status("participant", 5), now=float(t))  # heartbeats, nothing sent
    assert board.stalled(now=160.0, min_s=30.0) == [("participant", 60.0)]
    assert board.stalled(now=160.0, min_s=61.0) == []


def test_a_role_that_sends_no_data_is_never_named() -> None:
    """The recorder and the launcher send only clock offsets: they are not what stalls a trial."""
    board = StatusBoard(roles=["recorder"], trials=1)
    for t in range(0, 60, 5):
        counters = {"sent:bc/s/recorder/clock": t}
        board.update_status(
            RoleStatus(t_ns=0, role="recorder", pid=1, state="running", counters=counters), now=t
        )
    assert board.stalled(now=60.0, min_s=10.0) == []
