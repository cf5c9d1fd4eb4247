"""The lock-step runner on thesis Table 5.4's scenario (hover-ge) and the ``gcs sim`` command."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from gcs.cli import app
from gcs.sim.runner import LOG_COLUMNS, run_scenario
from gcs.sim.scenarios import hover_ge


@pytest.fixture(scope="module")
def table_5_4():
    spec = hover_ge()
    return {c: run_scenario(spec, c, seed=0) for c in ("pd", "ftc1", "ftc2")}


def test_ftc2_beats_pd_on_the_thesis_faults(table_5_4):
    assert table_5_4["ftc2"].metrics.rmse_m < table_5_4["pd"].metrics.rmse_m


@pytest.mark.xfail(
    strict=True,
    reason="measured: with the thesis's asymmetric ka+ = 0.3 / ka- = 0.1 and U[0.01, 0.2] steps "
    "every 0.1 s, FTC 1 is ~18 % worse than PD (RMSE 0.045 vs 0.038 from 5 s, seed 0): each "
    "fault step is compensated at 0.3 and its removal at 0.1, leaving the vehicle high",
)
def test_ftc1_beats_pd_on_the_thesis_faults(table_5_4):
    assert table_5_4["ftc1"].metrics.rmse_m < table_5_4["pd"].metrics.rmse_m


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
    assert "0.0214" in result.output and "ftc2" in result.output
    record = json.loads(out.read_text())
    assert set(record["controllers"]) == {"pd", "ftc1", "ftc2"}
    assert record["controllers"]["ftc2"]["rmse"] < record["controllers"]["pd"]["rmse"]
    assert record["thesis"]["pd"] == 0.0214 and "stochastic" in record


def test_gcs_sim_rejects_an_unknown_fault():
    result = CliRunner().invoke(app, ["sim", "hover-ge", "--fault", "nope"])
    assert result.exit_code == 2 and "unknown" in result.output
