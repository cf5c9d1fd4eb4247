"""End to end: ``gcs fly`` on the built-in SITL over loopback UDP, FTC 1 against PD.

Two real flights of the bebop-hover mission (take-off, SLAM init, step to 0.48 m, hold, land)
on the same seed: the product FTC 1 row (``ftc1_kf``: kalman detector, eq. 5.27-5.28) and PD.
The seed has GE fault episodes during the hold; everything else (SITL process, UDP, frames,
SLAM, detector, guard, records) is the product's own code path.
"""

from __future__ import annotations

import asyncio
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from pymavlink import mavutil

from core.flightlog.contract import FLIGHT_LOG_COLUMNS
from core.flightlog.notes import NOTE_NAMES
from gcs.app.fly import FlyRequest, fly_once
from gcs.record.run_metrics import episode_scores
from gcs.scenarios import EPISODE_THRESHOLD_M
from gcs.viz.rrd_contents import entity_archetypes
from tests.support.flight_settings import flight_settings

pytestmark = pytest.mark.e2e  # a flight or a whole pipeline: not the fast subset

SEED = 3
HOLD_S = 20.0


def fly(tmp: Path, controller: str, rerun_mode: str) -> dict:
    settings = flight_settings({"scenario.duration_s": HOLD_S, "rerun.mode": rerun_mode})
    return asyncio.run(fly_once(settings, FlyRequest(controller, SEED), tmp / controller))


@pytest.fixture(scope="module")
def flights(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:
    tmp = tmp_path_factory.mktemp("fly")
    return {"ftc1_kf": fly(tmp, "ftc1_kf", "file"), "pd": fly(tmp, "pd", "off")}


def test_ftc1_flight_lands_with_slam_and_detects_a_fault_episode(flights):
    r = flights["ftc1_kf"]
    assert r.get("error") is None, r.get("error")
    assert r["landed"] is True
    assert any("SLAM initialised" in e for e in r["events"])
    assert np.isfinite(r["slam_ate"]) and r["slam_ate_fraction"] < 0.02
    df = pd.read_csv(r["files"]["csv"])
    ok = df["delta_true"].notna()
    present = (df["delta_true"][ok].abs() >= EPISODE_THRESHOLD_M).to_numpy()
    flagged = (df["fault_flag"][ok] > 0.5).to_numpy()
    _, episode_recall, n_faults, _ = episode_scores(flagged, present)
    assert n_faults >= 1, "the seed must have a fault episode in the flight"
    assert episode_recall * n_faults >= 1, "no fault episode was detected"


def test_ftc1_rmse_is_below_pd_on_the_same_seed(flights):
    ftc1, pd_ = flights["ftc1_kf"], flights["pd"]
    assert pd_.get("error") is None and pd_["landed"] is True
    assert ftc1["rmse"] < pd_["rmse"], (ftc1["rmse"], pd_["rmse"])


def test_ftc1_flight_records_are_readable(flights):
    files = flights["ftc1_kf"]["files"]
    df = pd.read_csv(files["csv"])
    assert set(FLIGHT_LOG_COLUMNS) <= set(df.columns)
    assert len(df) > 100 and df["t"].is_monotonic_increasing

    tlog = mavutil.mavlink_connection(files["tlog"])
    names: set[str] = set()
    while (msg := tlog.recv_match(type="NAMED_VALUE_FLOAT")) is not None:
        names.add(msg.name.rstrip("\x00") if isinstance(msg.name, str) else msg.name.decode())
    assert set(NOTE_NAMES.values()) | {"ALT_DELTA"} <= names

    found = entity_archetypes(files["rrd"])  # the recording as rerun's reader sees it
    for entity, archetypes in {
        "/world/floor": {"Mesh3D"},
        "/world/vehicle": {"Transform3D"},
        "/world/vehicle/camera": {"Transform3D"},
        "/world/vehicle/camera/image": {"Pinhole", "EncodedImage"},
        "/world/vehicle/camera/image/tracked": {"Points2D"},
        "/world/map": {"Points3D"},
        "/world/slam/path/0000": {"LineStrips3D"},
        "/world/truth/path/0000": {"LineStrips3D"},
        "/signals/height/z_vision": {"Scalars"},
        "/signals/detector/fault_flag": {"Scalars"},
        "/signals/command/vz_cmd": {"Scalars"},
        "/events": {"TextLog"},
    }.items():
        assert archetypes <= found.get(entity, set()), (entity, found.get(entity))
    rrd_bytes, tlog_bytes = Path(files["rrd"]).stat().st_size, Path(files["tlog"]).stat().st_size
    assert rrd_bytes < tlog_bytes, (rrd_bytes, tlog_bytes)  # the .tlog carries every JPEG too

    report = Path(files["report"])
    assert report.is_file() and "ftc1_kf" in report.read_text(encoding="utf-8")
