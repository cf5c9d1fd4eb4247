"""Real ArduCopter SITL firmware on the project's physics (needs GEBRIDGE_ARDUCOPTER)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

FIRMWARE = os.environ.get("GEBRIDGE_ARDUCOPTER")
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not FIRMWARE, reason="GEBRIDGE_ARDUCOPTER unset: path of a built arducopter SITL binary"
    ),
]


def test_firmware_takes_off_hovers_on_learned_thrust_and_lands() -> None:
    probe = Path(__file__).with_name("arducopter_probe.py")
    script = 'ip link set lo up && exec "$@"'
    done = subprocess.run(
        ["unshare", "-n", "bash", "-c", script, "bash", sys.executable, str(probe)],
        capture_output=True, text=True, timeout=240, cwd=probe.parents[1],
    )  # fmt: skip
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert "error" not in result, result
    assert result["hover_z_ned_m"] == pytest.approx(-0.5, abs=0.15)
    assert result["mot_thst_hover"] == pytest.approx(0.40, abs=0.05)  # physics: 1 / 2.5
    assert result["landed"]
