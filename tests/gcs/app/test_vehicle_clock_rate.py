"""A firmware's pace is observed: waits of vehicle time last as long at any speed."""

from __future__ import annotations

import pytest

from gcs.app.vehicle_clock import RATE_BOUNDS, VehicleClock


def _feed(clock: VehicleClock, rate: float, wall_s: float, step_s: float = 0.02) -> None:
    """Timestamps of a vehicle running at ``rate`` x real time, arriving every ``step_s``."""
    n = round(wall_s / step_s)
    for k in range(n + 1):
        clock.observe(100.0 + rate * k * step_s, received_s=1000.0 + k * step_s)


@pytest.mark.parametrize("rate", [0.5, 1.0, 3.0, 8.0])
def test_the_rate_of_a_vehicle_is_observed_from_its_timestamps(rate: float) -> None:
    clock = VehicleClock(None)
    assert clock.rate == 1.0  # until measured
    _feed(clock, rate, 5.0)
    assert clock.rate == pytest.approx(rate, rel=1e-6)
    # extrapolation between timestamps runs at that pace
    assert clock.at(1000.0 + 5.0 + 0.1) == pytest.approx(100.0 + rate * 5.1, rel=1e-6)


def test_a_known_rate_is_not_replaced_and_an_observed_one_is_bounded() -> None:
    known = VehicleClock(2.0)
    _feed(known, 6.0, 5.0)
    assert known.rate == 2.0
    stalled = VehicleClock(None)
    _feed(stalled, 0.001, 5.0)  # time barely moves: bounded, not a wait without end
    assert stalled.rate == RATE_BOUNDS[0]
