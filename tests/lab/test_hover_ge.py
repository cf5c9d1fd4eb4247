"""The lock-step runner on thesis Table 5.4's scenario (hover-ge) and the ``gcs sim`` command."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from gcs.scenarios import hover_ge
from lab.cli import app
from lab.sim.runner import LOG_COLUMNS, run_scenario


@pytest.fixture(scope="module")
def table_5_4():
    spec = hover_ge()
    return {c: run_scenario(spec, c, seed=0) for c in ("pd", "ftc1", "ftc1_sign", "ftc2")}


@pytest.fixture(scope="module")
def ten_seeds():
    spec = hover_ge()
    return {
        c: np.array([run_scenario(spec, c, seed=s).metrics.rmse_m for s in range(10)])
        for c in ("pd", "ftc1", "ftc2")
    }


def test_hover_ge_has_the_rows_of_table_5_4_and_the_authors_loops():
    spec = hover_ge()
    assert list(spec.controllers) == ["pd", "ftc1", "ftc1_sign", "ftc2"]
    assert spec.controllers["ftc1"].params["asymmetry"] == "rate"
    assert spec.controllers["ftc1_sign"].params["asymmetry"] == "fault"
    assert spec.fault_params["sample_period_s"] == 0.2 and spec.inertial_period_s == 0.2
    assert not spec.inner_anti_windup and spec.actuator_lag_s == 0.0


def test_ftc2_beats_pd_on_the_thesis_faults(table_5_4):
    assert table_5_4["ftc2"].metrics.rmse_m < table_5_4["pd"].metrics.rmse_m


def test_the_default_reading_has_the_thesis_ordering_and_pd_near_0_0214(ten_seeds):
    """Measured (20 seeds): PD 0.0194, FTC 1 0.0158 (+23.0 %), FTC 2 0.0148 (+30.9 %);
    thesis 0.0214, 0.0172 (+24.4 %), 0.0155 (+38.1 %)."""
    pd, ftc1, ftc2 = ten_seeds["pd"], ten_seeds["ftc1"], ten_seeds["ftc2"]
    assert 0.016 < pd.mean() < 0.025
    assert pd.mean() > ftc1.mean() > ftc2.mean()
    assert np.count_nonzero(ftc1 < pd) >= 8 and np.count_nonzero(ftc2 < pd) >= 8


def test_anti_windup_would_hide_the_fault_from_the_vehicle():
    """The author's PI has no anti-windup: a fault step saturates it and the integral carries
    the step; with anti-windup the vehicle barely moves (PD RMSE ~0.003)."""
    spec = hover_ge()
    frozen = dataclasses.replace(spec, inner_anti_windup=True)
    assert run_scenario(frozen, "pd", seed=1).metrics.rmse_m < 0.5 * (
        run_scenario(spec, "pd", seed=1).metrics.rmse_m
    )


def test_both_ftc_beat_pd_on_stochastic_ge_faults():
    spec = hover_ge("stochastic_ge")
    mean = {
        c: np.mean([run_scenario(spec, c, seed=s).metrics.rmse_m for s in range(3)])
        for c in ("pd", "ftc1", "ftc2")
    }
    assert mean["ftc1"] < mean["pd"] and mean["ftc2"] < mean["pd"]


def test_the_run_follows_the_scenario_and_detects_the_faults(table_5_4):
    r = table_5_4["pd"]
    s = r.series
    assert len(s["t"]) == 600 and np.allclose(np.diff(s["t"]), 0.05)
    assert s["truth_z"][0] == 1.0 and abs(s["truth_z"][-1] - 0.5) < 0.05
    changed = s["t"][1:][np.diff(s["alt"]) != 0.0]  # y_r reaches the outer loop every 0.2 s
    assert changed.size > 50 and np.allclose(np.round(changed / 0.2) * 0.2, changed)
    assert r.altimeter_truth["published"].sum() == 150
    assert r.metrics.precision > 0.6 and r.metrics.recall > 0.6
    assert r.metrics.rmse_full_m > r.metrics.rmse_m  # the whole run includes the 0.5 m step


def test_same_seed_same_arrays_other_seed_other_faults():
    spec = hover_ge()
    a, b, c = (run_scenario(spec, "ftc1", seed=s) for s in (3, 3, 4))
    for col in LOG_COLUMNS:
        assert np.array_equal(a.series[col], b.series[col]), col
    assert not np.array_equal(a.series["delta_true"], c.series["delta_true"])


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_flight_log_has_the_contract_columns(table_5_4, tmp_path, suffix):
    path = table_5_4["ftc2"].write_flight_log(tmp_path / f"log{suffix}")
    df = pd.read_csv(path) if suffix == ".csv" else pd.read_parquet(path)
    assert list(df.columns) == list(LOG_COLUMNS)
    assert np.allclose(df["truth_z"], table_5_4["ftc2"].series["truth_z"])


def test_gcs_sim_hover_ge_prints_the_table_and_writes_json(tmp_path):
    out = tmp_path / "t54.json"
    result = CliRunner().invoke(
        app,
        [
            "sim",
            "hover-ge",
            "--json",
            str(out),
            "--stochastic-seeds",
            "2",
            "--controllers",
            "pd,ftc1,ftc2",
        ],
    )
    assert result.exit_code == 0, result.output
    assert "0.0214" in result.output and "ftc2" in result.output and "+24.4 %" in result.output
    assert "+38.1 %" in result.output
    record = json.loads(out.read_text())
    assert set(record["controllers"]) == {"pd", "ftc1", "ftc2"}
    assert record["controllers"]["ftc2"]["rmse"] < record["controllers"]["pd"]["rmse"]
    thesis = record["thesis"]
    assert thesis["pd"]["rmse"] == 0.0214 and thesis["source"] == "Table 5.4"
    assert thesis["improvement_pct"]["ftc1"] == pytest.approx(24.41, abs=0.01)
    assert thesis["improvement_pct"]["ftc2"] == pytest.approx(38.06, abs=0.01)
    assert "stochastic" in record and record["stochastic"]["seeds"] == [0, 1]
    ftc2 = record["controllers"]["ftc2"]
    pd_rmse = record["controllers"]["pd"]["rmse"]
    assert ftc2["improvement_pct"] == pytest.approx(100.0 * (pd_rmse / ftc2["rmse"] - 1.0))


def test_gcs_sim_rejects_an_unknown_fault_or_controller():
    result = CliRunner().invoke(app, ["sim", "hover-ge", "--fault", "nope"])
    assert result.exit_code == 2 and "unknown" in result.output
    result = CliRunner().invoke(app, ["sim", "hover-ge", "--controllers", "pd,multi"])
    assert result.exit_code == 2 and "multi" in result.output and "ftc1_sign" in result.output


def test_gcs_sim_table_5_4_prints_the_readings_beside_the_thesis(tmp_path):
    out = tmp_path / "readings.json"
    args = ["sim", "table-5-4", "--seeds", "2", "--json", str(out)]
    result = CliRunner().invoke(app, [*args, "--reading", "default", "--reading", "y_i continuous"])
    assert result.exit_code == 0, result.output
    assert "0.0214" in result.output and "y_i continuous" in result.output
    rows = json.loads(out.read_text())["readings"]
    assert [r["reading"] for r in rows] == ["default", "y_i continuous"]
    assert rows[0]["ftc1_gap_points"] == pytest.approx(
        rows[0]["ftc1_improvement_pct"] - 24.41, abs=0.01
    )
    bad = CliRunner().invoke(app, ["sim", "table-5-4", "--reading", "nope"])
    assert bad.exit_code == 2 and "unknown reading" in bad.output
