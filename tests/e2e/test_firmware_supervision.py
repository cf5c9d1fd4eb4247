"""The physics process starts and stops its firmware, whichever ends first, tried with a PX4
STAND-IN process (tests/support/px4_standin_process.py: connects like PX4, answers idle controls) in
place of the binary, inside a loopback-only network namespace (port 4560 is then free) and a
PID namespace of its own (``pgrep`` sees only what the test started, not another test's or
another user's SITL)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.skipif(shutil.which("unshare") is None, reason="needs unshare -n")
ISOLATED = ["unshare", "-n", "-p", "-f", "--mount-proc", "bash", "-c"]
"""Loopback-only network, own PIDs (``-f``: bash is the namespace's first process)."""

SCRIPT = r"""
set -e
ip link set lo up
FW=$1/fake-px4
printf '#!/bin/sh\nexec %s %s "$@"\n' "$PY" "$STANDIN" > $FW && chmod +x $FW
$PY -m sitl --px4-sim --start-firmware --firmware-binary $FW --firmware-param EKF2_GND_EFF_DZ=0 \
    --camera-url none --no-camera --speed 0 --run-dir $1 > $1/sitl.log 2>&1 &
SITL=$!
for i in $(seq 1 150); do grep -q "FIRMWARE READY" $1/sitl.log && break; sleep 0.2; done
grep -q "FIRMWARE READY" $1/sitl.log
FWPID=$(pgrep -f "$STANDIN" | head -1)
echo "firmware $FWPID"
if [ "$2" = stop-physics ]; then kill -TERM $SITL; wait $SITL || true
else kill -KILL $FWPID; wait $SITL || true; fi
sleep 0.5
if kill -0 $FWPID 2>/dev/null; then echo "firmware alive"; else echo "firmware gone"; fi
if kill -0 $SITL 2>/dev/null; then echo "physics alive"; else echo "physics gone"; fi
"""


@pytest.mark.parametrize("how", ["stop-physics", "kill-firmware"])
def test_firmware_and_physics_end_together(tmp_path: Path, how: str) -> None:
    env = {
        **os.environ,
        "PY": sys.executable,
        "STANDIN": str(ROOT / "tests" / "support" / "px4_standin_process.py"),
    }
    done = subprocess.run(
        [*ISOLATED, SCRIPT, "bash", str(tmp_path), how],
        capture_output=True, text=True, timeout=120, cwd=ROOT, env=env,
    )  # fmt: skip
    out = done.stdout + done.stderr + (tmp_path / "sitl.log").read_text(errors="replace")
    assert "firmware gone" in done.stdout and "physics gone" in done.stdout, out
    params = (tmp_path / "px4-work" / "params.txt").read_text()
    assert "PX4_PARAM_EKF2_GND_EFF_DZ=0" in params and "PX4_PARAM_MPC_THR_HOVER=0.40" in params
    log = (tmp_path / "sitl.log").read_text()
    assert "PX4 connected" in log and "lock-step from" in log
    if how == "kill-firmware":
        assert "firmware exited" in log


GCS_SCRIPT = r"""
ip link set lo up
FW=$1/fake-px4
printf '#!/bin/sh\nexec %s %s "$@"\n' "$PY" "$STANDIN" > $FW && chmod +x $FW
cd $1 && GEBRIDGE_PX4=$FW $PY -c "from lab.cli import app; app(prog_name='gcs')" fly \
    --firmware px4 --controller pd --rerun off
echo "gcs rc=$?"
sleep 0.5
if pgrep -f "^$PY $STANDIN" > /dev/null; then echo "firmware alive"; else echo "firmware gone"; fi
if pgrep -f "m [s]itl --px4-sim" > /dev/null; then echo "physics alive"
else echo "physics gone"; fi
"""


def test_gcs_fly_firmware_stops_physics_and_firmware_when_the_flight_fails(
    tmp_path: Path,
) -> None:
    """The stand-in never talks MAVLink on 14540: the flight fails its first check, and
    nothing it started outlives it."""
    env = {
        **os.environ,
        "PY": sys.executable,
        "STANDIN": str(ROOT / "tests" / "support" / "px4_standin_process.py"),
    }
    done = subprocess.run(
        [*ISOLATED, GCS_SCRIPT, "bash", str(tmp_path)],
        capture_output=True, text=True, timeout=180, cwd=ROOT, env=env,
    )  # fmt: skip
    out = done.stdout + done.stderr
    assert "gcs rc=1" in out and "no HEARTBEAT" in out, out
    assert "firmware gone" in out and "physics gone" in out, out
    logs = list(tmp_path.glob("runs/*/physics-firmware.log"))
    assert logs and "FIRMWARE READY" in logs[0].read_text()
