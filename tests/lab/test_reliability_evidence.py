"""Reading a chaos flight's evidence: the SITL's simulation time at a wall time, from its log
lines, when a loaded SITL fell behind its speed factor half-way (its clock re-anchored)."""

from __future__ import annotations

import pytest

from lab.reliability.evidence import SitlEvent, sim_time_of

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
