"""The inbox between zenoh's threads and a role's main loop: batches in arrival order, an explicit
bound and what happens when it is full."""

from __future__ import annotations

import threading
import time

from runtime.bus import Inbox


def test_take_gives_everything_queued_in_order_at_most_limit() -> None:
    inbox: Inbox[int] = Inbox()
    for i in range(5):
        inbox.put(i)
    assert inbox.take(limit=3) == [0, 1, 2]
    assert inbox.take() == [3, 4]
    t0 = time.monotonic()
    assert inbox.take(timeout_s=0.05) == []
    assert time.monotonic() - t0 >= 0.04  # it waited for a first item


def test_a_full_blocking_inbox_holds_the_putter_until_the_loop_takes() -> None:
    inbox: Inbox[int] = Inbox(bound=2, when_full="block")
    inbox.put(0)
    inbox.put(1)
    done = threading.Event()

    def put_third() -> None:
        inbox.put(2)
        done.set()

    putter = threading.Thread(target=put_third)
    putter.start()
    assert not done.wait(0.2)  # blocked: nothing is lost, the publisher is pushed back
    assert inbox.take(limit=1) == [0]
    assert done.wait(5)
    putter.join()
    assert inbox.take() == [1, 2]
    assert inbox.dropped == 0


def test_a_full_dropping_inbox_counts_what_it_drops() -> None:
    inbox: Inbox[int] = Inbox(bound=2, when_full="drop")
    for i in range(5):
        inbox.put(i)
    assert inbox.take() == [0, 1]
    assert inbox.dropped == 3


def test_batches_end_with_stop() -> None:
    inbox: Inbox[str] = Inbox()
    stop = threading.Event()
    inbox.put("a")
    seen = []
    for batch in inbox.batches(stop, timeout_s=0.01):
        seen.append(batch)
        stop.set()
    assert seen == [["a"]]
