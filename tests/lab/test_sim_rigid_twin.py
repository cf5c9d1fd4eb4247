"""The 6-DOF lock-step twin of ``gcs fly`` and the per-episode detection scores."""

from __future__ import annotations

import numpy as np
import pytest

from gcs.app.flight_data import FlightPlan
from gcs.record.run_metrics import episode_scores, episodes
from gcs.scenarios import PRODUCT_DETECTOR, bebop_hover, make_detector
from lab.sim.rigid_twin import TAKEOFF_S, fly_twin
from lab.sim.runner import run_scenario
from plugins.detectors.kalman import KalmanDetector
from plugins.detectors.residual import ResidualDetector


@pytest.fixture(scope="module")
def twin_runs():
    spec = fly_twin(bebop_hover(), hold_s=10.0)
    return spec, {c: run_scenario(spec, c, seed=1) for c in ("pd", "ftc1_kf")}


def test_twin_flies_the_fly_plan_on_the_6dof_vehicle(twin_runs):
    spec, runs = twin_runs
    assert spec.airframe.dynamics == "rigid_body" and spec.step_at_s == TAKEOFF_S + 4.0
    assert spec.rmse_from_s == spec.step_at_s + FlightPlan().rmse_after_step_s
    s = runs["pd"].series
    t, z, ref = s["t"], s["truth_z"], s["z_ref"]
    assert z[0] < 0.1  # on the floor, then the autopilot's take-off
    at_start = np.argmin(np.abs(t - TAKEOFF_S))
    assert abs(z[at_start] - 1.0) < 0.06
    assert np.all(ref[t < spec.step_at_s - 1e-9] == 1.0) and np.all(
        ref[t >= spec.step_at_s] == 0.48
    )
    assert abs(np.mean(z[t > spec.duration_s - 2.0]) - 0.48) < 0.05
    assert np.all(np.isfinite(s["thrust_cmd"])) and 0.2 < np.median(s["thrust_cmd"]) < 0.6


def test_twin_is_seeded_and_rows_take_their_own_detector(twin_runs):
    spec, runs = twin_runs
    again = run_scenario(spec, "pd", seed=1)
    for col, values in runs["pd"].series.items():
        np.testing.assert_array_equal(values, again.series[col], err_msg=col)
    assert runs["ftc1_kf"].detector == "kalman" and runs["pd"].detector == "residual"
    det = make_detector(spec, "ftc1_kf")
    assert isinstance(det, KalmanDetector) and det.delta_on_m == PRODUCT_DETECTOR["delta_on_m"]
    assert isinstance(make_detector(spec, "ftc1"), ResidualDetector)


def test_episodes_and_episode_scores():
    present = np.array([0, 1, 1, 0, 0, 1, 1, 1, 0, 0, 0, 0], bool)
    flagged = np.array([0, 0, 1, 1, 0, 0, 0, 0, 0, 1, 0, 1], bool)
    assert episodes(present) == [(1, 3), (5, 8)]
    precision, recall, n_faults, n_flags = episode_scores(flagged, present)
    assert (n_faults, n_flags) == (2, 3)
    assert recall == pytest.approx(0.5)  # the second fault episode has no flag
    assert precision == pytest.approx(1.0 / 3.0)  # two flag episodes overlap no fault
    nan_p, nan_r, _, _ = episode_scores(np.zeros(4, bool), np.zeros(4, bool))
    assert np.isnan(nan_p) and np.isnan(nan_r)
