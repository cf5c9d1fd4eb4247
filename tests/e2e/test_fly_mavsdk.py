"""``gcs fly`` on the mavsdk backend (``link.backend: mavsdk``): the built-in SITL (PX4
personality) is flown through mavsdk 4.x end to end: preflight (streams asked over
MavlinkDirect), take-off, SLAM initialisation, the reference step, landing."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from gcs.app.fly import FlyRequest, fly_once
from tests.support.flight_settings import flight_settings

pytestmark = pytest.mark.e2e  # a flight or a whole pipeline: not the fast subset


@pytest.mark.slow
def test_gcs_fly_runs_on_the_mavsdk_backend(tmp_path: Path) -> None:
    # paced like the pymavlink flights (FRAME_ACK goes out through MavlinkDirect), at 2x: every
    # message crosses MavlinkDirect's JSON, and mavsdk drops callbacks that fall behind
    settings = flight_settings({"link.backend": "mavsdk", "scenario.duration_s": 6.0}, speed=2.0)
    r = asyncio.run(fly_once(settings, FlyRequest("pd", 3, echo=False), tmp_path / "run"))
    assert r.get("error") is None, r.get("error")
    assert r["landed"] is True
    assert any("SLAM initialised" in e for e in r["events"]), r["events"]
    assert any("reference step" in e for e in r["events"]), r["events"]
    assert r["preflight"]["request_result"]["ATTITUDE"] == "ACCEPTED"
