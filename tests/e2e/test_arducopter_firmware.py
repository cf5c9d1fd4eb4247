"""Real ArduCopter SITL firmware on the project's physics (needs GEBRIDGE_ARDUCOPTER)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from tests.support.isolated import ARDUCOPTER_MARKS, last_json, run_isolated

pytestmark = ARDUCOPTER_MARKS


def test_firmware_takes_off_hovers_with_matching_thrust_and_lands() -> None:
    probe = Path(__file__).with_name("arducopter_probe.py")
    result = last_json(run_isolated([sys.executable, str(probe)], 1200))
    assert "error" not in result, result
    assert result["hover_z_ned_m"] == pytest.approx(-0.5, abs=0.15)
    # The firmware's linearised throttle is the physical thrust fraction when the motor model
    # (PWM range, spin min/max, thrust expo) of the parameter file matches the physics'.
    assert result["firmware_throttle"] == pytest.approx(result["physics_hover_thrust"], abs=0.03)
    assert result["landed"]
