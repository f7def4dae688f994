"""A role's loop age leaves out the time its main loop waited in a blocking put, also in the moment
after the put returns and before the loop checks in again."""

from __future__ import annotations

import time

from runtime.bus import Bus, BusSettings
from runtime.clock import SessionClock
from runtime.role import StopSignal


def test_a_long_put_that_has_just_returned_is_not_loop_age() -> None:
    stop = StopSignal()
    bus = Bus(BusSettings("age", ()), "eyetracker", SessionClock(time.time_ns()), stop.loop_age_s)
    stop.is_set()  # the loop checks in, then publishes
    with bus.waiting_on_bus():
        time.sleep(0.5)  # a slow receiver holds the put back
        assert bus.loop_age_s() < 0.1
    assert bus.loop_age_s() < 0.1  # returned, not yet checked in again: still not a silent loop
    time.sleep(0.3)
    assert bus.loop_age_s() >= 0.3  # the loop itself now stands still
