"""``gcs fly`` on an external URL refuses to arm, with the reason, when frames are missing, SLAM
cannot initialise or the estimator is unhealthy; without ``--arm`` it stops after the preflight.
Each test starts the built-in SITL alone (as a user would start a vehicle) and points
``gcs fly --url`` at it over loopback UDP; the vehicle must never be armed."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from pymavlink import mavutil

from core.settings import Settings
from gcs.app.fly import FlyRequest, fly_once
from tests.support.flight_settings import flight_settings
from tests.support.ports import free_port

pytestmark = pytest.mark.e2e  # a flight or a whole pipeline: not the fast subset


def start_vehicle(tmp: Path, settings: Settings, port: int, *extra: str) -> subprocess.Popen:
    config = tmp / "vehicle.yaml"
    config.write_text(yaml.safe_dump(settings.model_dump(mode="json")), encoding="utf-8")
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sitl",
            "--config",
            str(config),
            "--seed",
            "1",
            "--url",
            f"udpout://127.0.0.1:{port}",
            "--log-level",
            "WARNING",
            *extra,
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def fly_external(tmp: Path, vehicle: dict | None = None, *extra: str, arm: bool = True) -> dict:
    settings = flight_settings({"preflight.health_timeout_s": 3.0, **(vehicle or {})})
    port = free_port()
    proc = start_vehicle(tmp, settings, port, *extra)
    try:
        req = FlyRequest("pd", 1, url=f"udpin://127.0.0.1:{port}", arm=arm, echo=False)
        result = asyncio.run(fly_once(settings, req, tmp / "run"))
    finally:
        proc.terminate()
        proc.wait(10)
    return result


def armed_ever(tlog: str) -> bool:
    log = mavutil.mavlink_connection(tlog)
    while (hb := log.recv_match(type="HEARTBEAT")) is not None:
        if hb.get_srcSystem() == 1 and hb.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED:
            return True
    return False


def assert_refused(result: dict, why: str) -> None:
    assert result["error"] is not None and result["error"].startswith("refusing to arm"), result
    assert why in result["error"], result["error"]
    assert not any(e.endswith(": armed") for e in result["events"]), result["events"]
    assert not armed_ever(result["files"]["tlog"])
    log = Path(result["files"]["log"]).read_text(encoding="utf-8")
    assert "refusing to arm" in log and " preflight " in log  # the GCS log beside the .tlog


@pytest.mark.slow
def test_missing_frames_refuse_arming(tmp_path: Path) -> None:
    result = fly_external(tmp_path, None, "--no-camera")
    assert_refused(result, "frames missing: 0.0 frames/s")
    assert result["preflight"]["altitude_source"] == "altitude"
    assert result["preflight"]["obtained_hz"]["ATTITUDE"] > 25.0


@pytest.mark.slow
def test_textureless_floor_refuses_arming(tmp_path: Path) -> None:
    plain = tmp_path / "plain.png"
    cv2.imwrite(str(plain), np.full((64, 64), 128, np.uint8))
    result = fly_external(tmp_path, {"world.floor_texture": str(plain)})
    assert_refused(result, "SLAM cannot initialise: the camera image has no texture")
    assert result["preflight"]["frame_rate_hz"] > 7.0


@pytest.mark.slow
def test_unhealthy_estimator_refuses_arming(tmp_path: Path) -> None:
    result = fly_external(tmp_path, {"autopilot.unhealthy_sensors": ["ABSOLUTE_PRESSURE"]})
    assert_refused(result, "unhealthy: ABSOLUTE_PRESSURE")


@pytest.mark.slow
def test_without_arm_only_the_preflight_runs(tmp_path: Path) -> None:
    result = fly_external(tmp_path, None, arm=False)
    assert result.get("error") is None, result
    assert result["armed"] is False and not armed_ever(result["files"]["tlog"])
    assert any("preflight ok" in e for e in result["events"]), result["events"]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text(encoding="utf-8"))
    assert summary["preflight"]["frame_rate_hz"] > 7.0
