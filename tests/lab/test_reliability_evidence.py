"""Reading a chaos flight's evidence: the SITL's simulation time at a wall time, from its log
lines, when a loaded SITL fell behind its speed factor half-way (its clock re-anchored)."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mav

from lab.chaos.proxy import TO_GCS, TO_VEHICLE
from lab.reliability.evidence import SetpointGaps, SitlEvent, sim_time_of

SPEED = 2.0


def events() -> list[SitlEvent]:
    """2x for 10 s of wall time, then (loaded) only 1x, one log line per wall second."""
    out = [SitlEvent(1000.0 + k, SPEED * k, f"line {k}") for k in range(11)]
    out += [SitlEvent(1010.0 + k, 20.0 + k, f"line {10 + k}") for k in range(1, 11)]
    return out


def test_the_time_follows_the_log_where_the_sitl_fell_behind() -> None:
    log = events()
    assert sim_time_of(log, 1004.5, SPEED) == pytest.approx(9.0)  # on the 2x part
    assert sim_time_of(log, 1015.5, SPEED) == pytest.approx(25.5)  # on the 1x part
    # one offset for the whole log would put 1015.5 s 5 s of simulation time off
    assert sim_time_of(log, 1015.5, SPEED) != pytest.approx(SPEED * 15.5)


def test_before_and_after_the_log_it_runs_at_the_speed_factor() -> None:
    log = events()
    assert sim_time_of(log, 999.0, SPEED) == pytest.approx(-2.0)
    assert sim_time_of(log, 1022.0, SPEED) == pytest.approx(34.0)
    assert sim_time_of([], 1000.0, SPEED) is None


def test_setpoint_gaps_are_counted_as_they_happen_without_keeping_each_time() -> None:
    setpoint = mav.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0xFFF, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
    ).pack(mav.MAVLink(None, srcSystem=255))
    heartbeat = mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav.MAVLink(None))
    gaps = SetpointGaps(longer_than_s=0.06)
    assert math.isnan(gaps.max_gap_s)
    for t in (0.0, 0.02, 0.04, 0.2, 0.22, 0.5):
        gaps(TO_VEHICLE, setpoint, t)
        gaps(TO_GCS, setpoint, t + 0.01)  # the other way: not a delivery to the vehicle
        gaps(TO_VEHICLE, heartbeat, t + 0.005)  # not a setpoint
    assert gaps.delivered == 6 and gaps.long_gaps == 2
    assert gaps.max_gap_s == pytest.approx(0.28)
