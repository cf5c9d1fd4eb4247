"""Campaign runs: executors agree, a killed driver loses no finished run and a re-run resumes,
summary and plots are written, the CLI reports bad specs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from lab.campaign.executors import LocalExecutor, RunFailed, SerialExecutor
from lab.campaign.runner import run_campaign
from lab.campaign.spec import parse_campaign
from lab.campaign.summary import write_summary
from lab.campaign.worker import TIMING_COLUMNS
from lab.cli import app

SHORT = {"duration_s": 8.0, "rmse_from_s": 4.0, "fault": "stochastic_ge",
         "fault_params.rate_hz": 0.5}  # fmt: skip


def small(name: str, seeds: int, **extra) -> dict:
    return {
        "name": name, "scenarios": ["hover-ge"], "controllers": ["pd", "ftc1"],
        "seeds": {"count": seeds}, "set": SHORT,
        "grid": {"fault_params.magnitude_m": [0.1, 0.3]}, **extra,
    }  # fmt: skip


def identity(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns=list(TIMING_COLUMNS)).reset_index(drop=True)


def test_local_pool_gives_the_serial_results_and_all_metrics(tmp_path):
    c = parse_campaign(small("agree", 2))
    serial = run_campaign(c, executor="serial", out_dir=tmp_path / "s", show_progress=False)
    local = run_campaign(c, executor="local", workers=2, out_dir=tmp_path / "l",
                         show_progress=False)  # fmt: skip
    assert serial.n_ran == local.n_ran == 8 and local.workers == 2
    pd.testing.assert_frame_equal(identity(serial.results), identity(local.results))
    df = local.results
    assert list(df["fault_params.magnitude_m"]) == [0.1] * 4 + [0.3] * 4
    for col in ("rmse_m", "max_abs_error_m", "precision", "recall", "effort_rms_m_s",
                "min_height_m", "episode_recall"):  # fmt: skip
        assert col in df
    assert (df["rmse_m"] > 0).all() and (df["max_abs_error_m"] >= df["rmse_m"]).all()
    # bigger faults, bigger errors (same seeds, so the same random draws)
    by = df.groupby("fault_params.magnitude_m")["rmse_m"].mean()
    assert by[0.3] > by[0.1]


@pytest.mark.e2e
def test_killed_driver_loses_no_finished_run_and_rerun_resumes(tmp_path):
    spec = small("crash", 15)
    spec["out"] = str(tmp_path / "crash")
    f = tmp_path / "crash.yaml"
    f.write_text(yaml.safe_dump(spec), encoding="utf-8")
    parts = tmp_path / "crash" / "parts"
    gcs = Path(sys.executable).with_name("gcs")
    proc = subprocess.Popen(
        [str(gcs), "campaign", str(f), "--executor", "serial", "--no-progress"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and proc.poll() is None:
        if parts.is_dir() and len(list(parts.glob("*.parquet"))) >= 5:
            os.kill(proc.pid, signal.SIGKILL)
            break
        time.sleep(0.01)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, "the campaign finished before it could be killed"
    survived = len(list(parts.glob("*.parquet")))
    assert 5 <= survived < 60
    resumed = run_campaign(parse_campaign(spec), executor="serial", show_progress=False)
    assert (resumed.n_skipped, resumed.n_ran) == (survived, 60 - survived)
    clean = run_campaign(parse_campaign(spec), executor="serial", out_dir=tmp_path / "clean",
                         show_progress=False)  # fmt: skip
    assert len(resumed.results) == 60 and resumed.results["run_key"].is_unique
    pd.testing.assert_frame_equal(identity(resumed.results), identity(clean.results))
    again = run_campaign(parse_campaign(spec), executor="serial", show_progress=False)
    assert (again.n_ran, again.n_skipped) == (0, 60)


def test_summary_table_and_plots_beside_the_table(tmp_path):
    c = parse_campaign(small("sum", 3))
    out = run_campaign(c, executor="serial", out_dir=tmp_path, show_progress=False)
    summary, files = write_summary(out.results, tmp_path)
    names = {p.name for p in files}
    assert names == {"summary.csv", "rmse_by_controller.png",
                     "rmse_vs_fault_params.magnitude_m.png"}  # fmt: skip
    for p in files:
        assert p.stat().st_size > (5000 if p.suffix == ".png" else 200)
    assert pd.read_csv(tmp_path / "summary.csv").shape[0] == 4
    row = summary[(summary["controller"] == "ftc1") & (summary["fault_params.magnitude_m"] == 0.3)]
    runs = out.results[(out.results["controller"] == "ftc1")
                       & (out.results["fault_params.magnitude_m"] == 0.3)]  # fmt: skip
    assert int(row["runs"].iloc[0]) == 3
    assert row["rmse_mean"].iloc[0] == pytest.approx(runs["rmse_m"].mean())
    assert row["rmse_sd"].iloc[0] == pytest.approx(runs["rmse_m"].std())


def test_cli_runs_a_campaign_and_rejects_a_bad_one(tmp_path):
    good = tmp_path / "good.yaml"
    good.write_text(yaml.safe_dump(small("cli", 1, out=str(tmp_path / "o"))), encoding="utf-8")
    res = CliRunner().invoke(app, ["campaign", str(good), "--executor", "serial", "--no-progress"])
    assert res.exit_code == 0, res.output
    assert "ran 4" in res.output and (tmp_path / "o" / "results.parquet").is_file()
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(small("cli", 1, grid={"fault_params.magnitud_m": [1]})))
    res = CliRunner().invoke(app, ["campaign", str(bad), "--executor", "serial"])
    assert res.exit_code == 2 and "magnitud_m" in res.output


def _boom(x: int) -> int:
    if x == 2:
        raise ValueError("bad input 2")
    return x


@pytest.mark.parametrize("make", [SerialExecutor, lambda: LocalExecutor(2)])
def test_executor_names_the_failed_run(make):
    with make() as ex:
        assert ex.map(_boom, [0, 1]) == [0, 1]
        with pytest.raises(RunFailed, match="run 2 failed: ValueError: bad input 2"):
            ex.map(_boom, [0, 1, 2, 3])
