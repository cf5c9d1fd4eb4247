"""Real PX4 SITL firmware on the project's physics (needs GEBRIDGE_PX4)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

FIRMWARE = os.environ.get("GEBRIDGE_PX4")
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not FIRMWARE, reason="GEBRIDGE_PX4 unset: path of a built px4 SITL binary"),
]


def probe(speed: float) -> dict:
    script = Path(__file__).with_name("px4_probe.py")
    done = subprocess.run(
        ["unshare", "-n", "bash", "-c", 'ip link set lo up && exec "$@"', "bash",
         sys.executable, str(script)],
        capture_output=True, text=True, timeout=400, cwd=script.parents[1],
        env={**os.environ, "PROBE_SPEED": str(speed)},
    )  # fmt: skip
    return dict(json.loads(done.stdout.strip().splitlines()[-1]))


def test_px4_flies_offboard_velocity_hovers_with_matching_thrust_and_lands() -> None:
    result = probe(1.0)
    assert "error" not in result, result
    assert result["autopilot"] == 12  # MAV_AUTOPILOT_PX4
    assert result["armed"] and result["offboard"] and result["landed"], result
    assert result["truth_alt_m"] == pytest.approx(0.65, abs=0.25)
    # PX4's thrust is the physical thrust fraction when THR_MDL_FAC and the propeller model
    # agree: in hover it commands weight / (4 T_max) = 0.40 out of ground effect (a little
    # less in it, at 0.5-0.7 m the GE ratio is a few per cent).
    assert result["physics_hover_thrust"] == pytest.approx(0.40, abs=0.04)
