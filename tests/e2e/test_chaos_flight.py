"""A small chaos flight in CI: the built-in SITL, the chaos proxy and ``gcs fly`` over real
loopback UDP. 5 % loss on the control link, a 0.7 s blackout (the guard holds within its
vision timeout and resumes), then a 2.5 s blackout (longer than COM_OF_LOSS_T: the SITL's own
failsafe holds within it, the mission ends and the vehicle lands). ~40 s wall.

Unpaced (a blackout would stop the FRAME_ACK too), so on a busy machine the ground station's
loop runs late and so does its guard: the guard's bound adds the loop's own lateness measured
in the same flight (p95 frame -> setpoint latency from the last packet's arrival, wall, times
the speed factor). Real time at 1x, not 2x: at 2x with one core busy the ground station fell
behind the stream (p95 latency up to 0.94 s) and, its clock now knowing how old its data is,
held or landed for stale vision rather than for the blackout; at 1x it keeps up
(docs/busy-machine-tests.md)."""

from __future__ import annotations

import asyncio
import re
from pathlib import Path

import pytest

from core.settings import load_settings
from lab.reliability.cases import SMOKE
from lab.reliability.flight import fly_case

pytestmark = pytest.mark.e2e  # a flight or a whole pipeline: not the fast subset

LOG_STEP_S = 0.01
"""Resolution of the SITL log's simulation times and of its wall clock fit."""


def test_bridge_survives_loss_and_blackouts(tmp_path: Path):
    settings = load_settings(
        overrides={"clock.speed_factor": 1.0, "scenario.duration_s": 16.0, "rerun.mode": "off"}
    )
    record = asyncio.run(fly_case(settings, SMOKE, 3, tmp_path / "run"))
    safety, failsafe = settings.safety, settings.autopilot.failsafe
    period_s = 1.0 / safety.setpoint_rate_hz
    late_s = (record.p95_latency_ms or 0.0) / 1e3 * settings.clock.speed_factor  # vehicle s
    guard_bound_s = safety.vision_timeout_s + period_s + late_s
    assert not record.crashed, record.error
    assert record.landed_safely, record.events
    assert len(record.blackouts) == 2, record.events
    short, long = record.blackouts
    # the guard holds once vision is stale (it is judged every setpoint period) ...
    assert short.guard_s is not None and short.guard_s <= guard_bound_s, (
        short,
        record.p95_latency_ms,
    )
    assert short.resumed and short.sitl_s is None  # ... and resumes; the SITL never noticed
    assert long.guard_s is not None and long.guard_s <= guard_bound_s, (long, record.p95_latency_ms)
    # the SITL's offboard-loss failsafe holds within COM_OF_LOSS_T of the last setpoint
    assert long.sitl_s is not None
    assert long.sitl_s <= failsafe.com_of_loss_t_s + 2 * LOG_STEP_S
    # the GCS sees the failsafe's HOLD or already its LAND, by the 1 Hz HEARTBEAT's phase
    assert not record.completed
    assert re.search(r"the vehicle switched to '(hold|land)'", record.error or ""), record.error
    assert any(e.endswith("landed") for e in record.events)
    assert record.setpoints_delivered > 100
