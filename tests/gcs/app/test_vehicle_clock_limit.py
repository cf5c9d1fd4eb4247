"""``VehicleClock.limit``: a paced simulation's clock is not extrapolated past where the
vehicle waits for the ground station (gcs.app.frame_ack)."""

from __future__ import annotations

import time

from gcs.app.vehicle_clock import VehicleClock


def test_the_limit_holds_the_estimate_until_a_timestamp_passes_it() -> None:
    clock = VehicleClock(rate=1000.0)  # 1 ms of wall = 1 s of vehicle time
    clock.observe(10.0)
    clock.limit(10.015)
    time.sleep(0.01)
    assert clock.now() == 10.015  # the vehicle waits there for our answer
    clock.limit(10.1)
    assert clock.now() == 10.1
    clock.observe(10.2)  # past the limit: the simulation stopped waiting
    time.sleep(0.01)
    assert clock.now() > 11.0
    clock.limit(5.0)  # a limit below what was seen never moves the clock back
    assert clock.now() > 11.0
