"""Real PX4 SITL firmware on the project's physics (needs GEBRIDGE_PX4)."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

from tests.support.isolated import last_json, run_isolated

FIRMWARE = os.environ.get("GEBRIDGE_PX4")
pytestmark = [
    pytest.mark.e2e,
    pytest.mark.slow,
    pytest.mark.skipif(not FIRMWARE, reason="GEBRIDGE_PX4 unset: path of a built px4 SITL binary"),
]


def probe(speed: float) -> dict:
    script = Path(__file__).with_name("px4_probe.py")
    return last_json(run_isolated([sys.executable, str(script)], 400, {"PROBE_SPEED": str(speed)}))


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


def tlog_counts(path: str) -> dict[str, int]:
    """Message counts of a .tlog, how many HEARTBEATs said autopilot 12 (PX4) and how many
    of those OFFBOARD (custom main mode 6)."""
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(path)
    counts: dict[str, int] = {"px4_heartbeat": 0, "offboard_heartbeat": 0}
    while (m := log.recv_match()) is not None:
        kind = m.get_type()
        counts[kind] = counts.get(kind, 0) + 1
        if kind == "HEARTBEAT" and m.autopilot == 12:
            counts["px4_heartbeat"] += 1
            counts["offboard_heartbeat"] += (m.custom_mode >> 16) & 0xFF == 6  # main mode
    return counts


MAX_RMSE_M = 0.12
"""Ceiling on a flight's height RMSE [m] against the truth: the hold's step is 0.5 m and the
fault up to ~0.2 m, so a vehicle that does not follow the reference is far above it; measured
on PX4 2026-12-25, seed 1: PD 0.052-0.062, inner_model 0.048-0.067 (docs/px4-firmware.md)."""


@pytest.mark.parametrize("backend", ["pymavlink", "mavsdk"])
def test_gcs_fly_firmware_px4_flies_pd_and_inner_model_offboard_and_lands(
    tmp_path: Path, backend: str
) -> None:
    root = Path(__file__).resolve().parents[2]
    run_json = tmp_path / "fly.json"
    gcs = [sys.executable, "-c", "from lab.cli import app; app(prog_name='gcs')", "fly",
           "--firmware", "px4", "--controller", "pd", "--controller", "inner_model",
           "--seed", "1", "--rerun", "off", "--backend", backend,
           "--json", str(run_json)]  # fmt: skip
    done = run_isolated(gcs, 900)
    assert run_json.is_file(), done.stdout[-2000:] + done.stderr[-2000:]
    runs = json.loads(run_json.read_text())["runs"]
    assert [r["controller"] for r in runs] == ["pd", "inner_model"]
    for run in runs:
        assert run.get("error") is None and run["landed"], (run["controller"], run.get("error"))
        assert run["rmse"] < MAX_RMSE_M, (run["controller"], run["rmse"])
        counts = tlog_counts(str(root / run["files"]["tlog"]))
        assert counts["px4_heartbeat"] > 20
        assert counts["offboard_heartbeat"] > 10  # the hold flew in OFFBOARD
        if backend == "pymavlink":  # its tlog also records what it sends (mavsdk's: received)
            assert counts.get("SET_POSITION_TARGET_LOCAL_NED", 0) > 100


def test_mavsdk_examples_run_against_real_px4() -> None:
    from core.settings import load_settings

    script = Path(__file__).with_name("px4_mavsdk_examples.py")
    result = last_json(run_isolated([sys.executable, str(script)], 600))
    assert "error" not in result, result
    tel, tko, off = result["telemetry"], result["takeoff_and_land"], result["offboard_velocity"]
    home = load_settings().autopilot
    assert tel["health_all_ok"] is True and tel["in_air"] is False, tel
    assert abs(tel["lat_deg"] - home.home_lat_deg) < 1e-4, tel
    assert abs(tel["lon_deg"] - home.home_lon_deg) < 1e-4, tel
    assert 0.0 < tel["battery_remaining"] <= 100.0, tel
    # PX4's Takeoff mode climbs to MIS_TAKEOFF_ALT (1 m in sitl/data/px4-bebop.params)
    assert tko.get("disarmed") and 0.7 < tko["altitude_after_10_s_m"] < 1.3, tko
    assert off.get("mode") == "OFFBOARD", off
    # 0.5 m/s for 3 s after PX4's 3 s take-off ramp, minus the spin-up
    assert 0.6 < off["climbed_m"] < 0.5 * 3.0 + 0.3, off
