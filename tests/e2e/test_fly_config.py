"""``gcs fly`` obeys the configuration's ``controller:`` and ``detector:`` sections.

A config file changes PD's gain kp1 (0.6 in the bebop-hover table -> 2.0) and the residual
detector's J_th (0.2 -> 0.001); the scenario's other values (kd1 = 0.2, W = diag(1, 0.5), the
0.5 m/s limit) stay beneath. The built outer loops carry the file's values, and one short real
flight on the built-in SITL records commands and flags that only those values explain.
"""

from __future__ import annotations

import asyncio
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from core.settings import Settings, load_settings
from gcs.app.fly import FlyRequest, fly_once
from gcs.app.scenario_flights import BebopHover, TablePass
from gcs.control.outer_loop import AltimeterSample
from gcs.slam.slam import SlamPose
from plugins.base import Reference
from tests.support.flight_settings import flight_overrides
from tests.support.paths import PROJECT_ROOT

KP1, KD1, J_TH, MAX_VZ = 2.0, 0.2, 0.001, 0.5
CONFIG = f"""
controller:
  name: pd
  params: {{kp1: {KP1}}}
detector:
  name: residual
  params: {{j_th: {J_TH}}}
"""


def config_file(tmp: Path, **overrides: object) -> Settings:
    path = tmp / "my.yaml"
    path.write_text(CONFIG, encoding="utf-8")
    return load_settings(path, overrides)


def test_both_scenarios_build_their_outer_loop_from_the_config(tmp_path: Path) -> None:
    settings = config_file(tmp_path)
    hover = BebopHover().outer_loop(settings, "pd", 0)
    assert (hover.controller.kp1, hover.controller.kd1) == (KP1, KD1)  # kd1: the scenario's
    assert hover.detector.j_th == J_TH and hover.detector.w[0, 0] == 1.0
    table = TablePass("6.3").outer_loop(settings, "pd", 0)
    assert table.controller.kp1 == KP1 and table.detector.residual.j_th == J_TH
    default = BebopHover().outer_loop(load_settings(), "pd", 0)
    assert (default.controller.kp1, default.detector.j_th) == (0.6, 0.2)


def pd_command(rows: pd.DataFrame, kp1: float, kd1: float) -> np.ndarray:
    """PD (eq. 5.22) on the recorded inputs: kp1 e + kd1 de/dt, de/dt = -d/dt y_v over the
    interval between two steps (0 at the first), clipped to the row limit."""
    t, y_v, z_ref = (rows[c].to_numpy() for c in ("t", "z_vision", "z_ref"))
    rate = np.concatenate([[0.0], np.diff(y_v) / np.diff(t)])
    return np.clip(kp1 * (z_ref - y_v) - kd1 * rate, -MAX_VZ, MAX_VZ)


@pytest.mark.e2e
@pytest.mark.slow
def test_a_flight_with_the_config_file_uses_its_gain_and_threshold(tmp_path: Path) -> None:
    settings = config_file(tmp_path, **flight_overrides({"scenario.duration_s": 6.0}))
    result = asyncio.run(fly_once(settings, FlyRequest("pd", 3), tmp_path / "run"))
    assert result.get("error") is None, result.get("error")
    rows = pd.read_csv(result["files"]["csv"])
    assert len(rows) > 50
    vz_cmd = rows["vz_cmd"].to_numpy()
    assert np.max(np.abs(vz_cmd - pd_command(rows, KP1, KD1))) < 1e-9
    assert np.max(np.abs(vz_cmd - pd_command(rows, 0.6, KD1))) > 0.01  # the table's kp1: not
    flag, j = rows["fault_flag"].to_numpy() > 0.5, rows["j"].to_numpy()
    assert np.array_equal(flag, j > J_TH)
    assert not np.array_equal(flag, j > 0.2)  # the table's J_th would flag other steps


def test_a_config_that_does_not_fit_the_scenario_is_refused_before_flying(tmp_path: Path) -> None:
    """scenario.duration_s 4 s is shorter than bebop-hover's 5 s RMSE start: exit code 2 with
    the offending values, and no vehicle started (no run folder written)."""
    from typer.testing import CliRunner

    from lab.cli import app

    path = tmp_path / "short.yaml"
    path.write_text("scenario:\n  duration_s: 4\n", encoding="utf-8")
    res = CliRunner().invoke(
        app, ["fly", "--controller", "pd", "--config", str(path), "--rerun", "off"]
    )
    assert res.exit_code == 2, res.output
    said = " ".join(res.output.split())
    assert "does not fit bebop-hover: rmse_from_s = 5.0 s lies outside the 4.0 s flight" in said


def test_the_firmware_vehicle_file_takes_y_i_from_the_slam_altitude_rate() -> None:
    """sitl/data/arducopter-bebop.gcs.yaml: y_i = d/dt of the SLAM altitude over the frame
    times, whatever the autopilot's vz says (its EKF fuses the faulty height); J_th 0.1."""
    path = PROJECT_ROOT / "sitl" / "data" / "arducopter-bebop.gcs.yaml"
    outer = BebopHover().outer_loop(load_settings(path), "ftc1", 0)
    assert outer.detector.j_th == 0.1 and outer.detector.w[0, 0] == 1.0
    q = np.array([1.0, 0.0, 0.0, 0.0])
    y_r = AltimeterSample(0.0, 0.5)
    steps = [
        outer.step(
            SlamPose(t, True, np.array([0.0, 0.0, z]), q, 50, "ok"), Reference(0.5), y_r, 9.0, 0.0
        )
        for t, z in ((1.0, 0.50), (1.1, 0.48), (1.2, 0.47))
    ]
    assert [s.meas.y_i_m_s for s in steps] == pytest.approx([0.0, -0.2, -0.1])
    default = BebopHover().outer_loop(load_settings(), "ftc1", 0)
    step = default.step(
        SlamPose(1.0, True, np.array([0.0, 0.0, 0.5]), q, 50, "ok"), Reference(0.5), y_r, 9.0, 0.0
    )
    assert step.meas.y_i_m_s == 9.0  # the autopilot's vz by default
