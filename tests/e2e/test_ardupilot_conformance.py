"""One mission-level test, two ArduCopters: the built-in ArduPilot personality always, the real
ArduCopter SITL firmware when ``GEBRIDGE_ARDUCOPTER`` names its binary. Both must: report
GUIDED as mode 4 and LAND as 9, refuse a take-off while disarmed, arm, take off to 1 m in GUIDED,
climb on SET_POSITION_TARGET_LOCAL_NED velocity setpoints, stop GUID_TIMEOUT (3 s) after the
last setpoint, land and disarm. The probe (tests/e2e/autopilot_probe.py) also measures the rows of
docs/conformance.md."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.e2e.autopilot_probe import CLIMB_M_S, CLIMB_S, ENV_FIRMWARE, TAKEOFF_M, run

pytestmark = pytest.mark.e2e  # a flight or a whole pipeline: not the fast subset

GUID_TIMEOUT_S = 3.0


def probe(kind: str, tmp: Path) -> dict:
    if kind == "builtin":
        return run("builtin")
    if not os.environ.get(ENV_FIRMWARE):
        pytest.skip(f"{ENV_FIRMWARE} is not set (path of a built ArduCopter SITL binary)")
    out = tmp / "probe.json"
    script = Path(__file__).with_name("autopilot_probe.py")
    done = subprocess.run(
        [sys.executable, str(script), "--vehicle", "arducopter", "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(out.read_text(encoding="utf-8"))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["builtin", "arducopter"])
def test_guided_mission_on_arducopter(kind: str, tmp_path: Path) -> None:
    r = probe(kind, tmp_path)
    assert r["guided_custom_mode"] == 4, r
    assert r["takeoff_disarmed"] != "ACCEPTED", r
    assert r["arm"] == "ACCEPTED" and r["rearm"] == "ACCEPTED", r
    assert r["takeoff"] == "ACCEPTED", r
    assert abs(r["takeoff_alt_m"] - TAKEOFF_M) < 0.2, r
    assert abs(r["climb_m"] - CLIMB_M_S * CLIMB_S) < 0.25, r
    assert GUID_TIMEOUT_S - 1.0 < r["guided_timeout_stop_s"] < GUID_TIMEOUT_S + 3.0, r
    assert r["landed_disarmed"] is True and r["land_custom_mode"] == 9, r
    assert r["final_alt_m"] < 0.3, r
