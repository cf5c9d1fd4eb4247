"""End to end: the built-in SITL renders through a distorted lens (camera.calibration_file)
and ``gcs fly`` flies on its frames; with the lens's calibration the SLAM altitude error stays
within 1 cm of the same flight through an ideal pinhole. (Without it the error is measured by
benchmarks/bench_lens.py, and offline in test_calibrate.py.)"""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from core.camera.calibration import EXAMPLE_LENS_FILE
from gcs.app.fly import FlyRequest, fly_once
from tests.support.flight_settings import flight_settings

pytestmark = [pytest.mark.e2e, pytest.mark.slow]


def fly(run_dir: Path, lens_file: str | None) -> dict:
    settings = flight_settings(
        {"scenario.duration_s": 10.0, "camera.calibration_file": lens_file}
    )
    return asyncio.run(fly_once(settings, FlyRequest("pd", 1), run_dir))


def test_distorted_lens_flight_with_its_calibration(tmp_path: Path) -> None:
    pinhole = fly(tmp_path / "pinhole", None)
    lens = fly(tmp_path / "lens", str(EXAMPLE_LENS_FILE))
    for r in (pinhole, lens):
        assert r.get("error") is None, r.get("error")
        assert r["landed"] is True and r["steps"] > 100
    assert abs(lens["slam_z_rmse"] - pinhole["slam_z_rmse"]) < 0.01, (
        lens["slam_z_rmse"],
        pinhole["slam_z_rmse"],
    )
