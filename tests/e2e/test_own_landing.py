"""The summary says what the vehicle did when the ground station's landing fails (issue 25):
a real flight on the built-in SITL over loopback UDP whose land command the vehicle refuses
(the refusal is injected into the pymavlink backend's ``land``, as a firmware busy with its own
failsafe answers DENIED). The mission stops its setpoint stream, the vehicle's own
offboard-loss failsafe lands it, and ``summary.json`` reports ``landed: true, landed_by:
vehicle`` from the vehicle's telemetry (EXTENDED_SYS_STATE ON_GROUND / disarmed), which the
.tlog shows too. Before the fix the summary said ``landed: false``."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import pytest
from pymavlink import mavutil

from gcs.app.fly import FlyRequest, fly_once
from gcs.link.api import CommandDenied
from gcs.link.pymavlink.action import PymavlinkAction
from tests.support.flight_settings import flight_settings

pytestmark = pytest.mark.slow
MAV_LANDED_STATE_ON_GROUND = 1


async def _refused_land(self: PymavlinkAction) -> None:
    raise CommandDenied.refused("NAV_LAND", "DENIED", "injected: land refused")


def _tlog_end_state(path: Path) -> tuple[int | None, bool | None]:
    """The last EXTENDED_SYS_STATE landed state and HEARTBEAT armed flag of the vehicle."""
    log = mavutil.mavlink_connection(str(path))
    landed, armed = None, None
    while (msg := log.recv_match(type=["EXTENDED_SYS_STATE", "HEARTBEAT"])) is not None:
        if msg.get_srcSystem() != 1 or msg.get_srcComponent() != 1:
            continue
        if msg.get_type() == "EXTENDED_SYS_STATE":
            landed = msg.landed_state
        else:
            armed = bool(msg.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    return landed, armed


def test_a_refused_land_reports_the_vehicles_own_landing(tmp_path: Path) -> None:
    settings = flight_settings({"scenario.duration_s": 6.0})
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(PymavlinkAction, "land", _refused_land)
        asyncio.run(fly_once(settings, FlyRequest("pd", 2, echo=False), tmp_path / "run"))
    summary = json.loads((tmp_path / "run" / "summary.json").read_text(encoding="utf-8"))
    events = summary["events"]
    assert any("landing failed" in e and "injected: land refused" in e for e in events), events
    assert summary["landed"] is True, events
    assert summary["landed_by"] == "vehicle"
    assert any("landed by the vehicle itself" in e for e in events), events
    landed_state, armed = _tlog_end_state(Path(summary["files"]["tlog"]))
    assert landed_state == MAV_LANDED_STATE_ON_GROUND or armed is False, (landed_state, armed)
