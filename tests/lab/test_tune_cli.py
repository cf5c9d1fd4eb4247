"""``gcs tune``: spec validation, a small FTC 1 tuning on held-out seeds, the full model, and
the same optimum on the process pool as in-process."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from lab.campaign.executors import LocalExecutor, SerialExecutor
from lab.cli import app
from lab.tune.optimize import fd_gradient, polak_ribiere
from lab.tune.problems import ReducedObjective
from lab.tune.reduced_model import PDTuning
from lab.tune.spec import TuneSpecError, load_tuning, parse_tuning
from tests.support.paths import PROJECT_ROOT

FTC1 = {
    "name": "ftc1-small", "problem": "scenario",
    "runs": [{"method": "cg", "gradient": "forward"}],
    "fd_step": 0.3, "max_iter": 1, "ftol": 0.0,
    "scenario": {
        "scenario": "hover-ge", "controller": "ftc1", "baseline": "pd",
        "set": {"fault": "stochastic_ge", "duration_s": 12.0, "fault_params.rate_hz": 0.5,
                "fault_params.magnitude_m": 0.3},
        "params": [
            {"path": "controllers.ftc1.params.ka_pos", "initial": 0.3, "lower": 0.0, "upper": 1.0},
            {"path": "detector_params.j_th", "initial": 0.2, "lower": 0.01, "upper": 2.0},
        ],
        "train_seeds": [0, 1, 2], "test_seeds": [50, 51, 52],
    },
}  # fmt: skip


def test_spec_errors_name_the_key():
    with pytest.raises(TuneSpecError, match="adjoint gradient is implemented for problem"):
        parse_tuning({**FTC1, "runs": [{"method": "cg", "gradient": "adjoint"}]})
    with pytest.raises(TuneSpecError, match="must not overlap"):
        parse_tuning({**FTC1, "scenario": {**FTC1["scenario"], "test_seeds": [2, 3]}})
    with pytest.raises(TuneSpecError, match=r"runs\.0\.method"):
        parse_tuning({**FTC1, "runs": [{"method": "newton"}]})
    with pytest.raises(TuneSpecError, match="takes section 'reduced'"):
        parse_tuning({"name": "x", "problem": "reduced_pd", "full": {}})
    with pytest.raises(TuneSpecError, match=r"reduced\.initial"):
        parse_tuning({"name": "x", "problem": "reduced_pd", "reduced": {"initial": [1.0]}})


def test_example_tuning_files_are_valid():
    files = sorted(PROJECT_ROOT.joinpath("campaigns", "tuning").glob("*.yaml"))
    assert len(files) >= 3
    for f in files:
        load_tuning(f)


def test_ftc1_tuning_reports_held_out_rmse_before_and_after(tmp_path):
    f = tmp_path / "ftc1.yaml"
    f.write_text(yaml.safe_dump(FTC1), encoding="utf-8")
    out = tmp_path / "ftc1.json"
    res = CliRunner().invoke(
        app, ["tune", str(f), "--executor", "local", "--workers", "2", "--json", str(out)]
    )
    assert res.exit_code == 0, res.output
    rec = json.loads(out.read_text())
    run = rec["runs"][0]
    assert rec["test_seeds"] == [50, 51, 52] and rec["workers"] == 2
    assert run["J"] < run["train_rmse_before"]  # one CG step lowers the training cost
    assert set(run["values"]) == {"controllers.ftc1.params.ka_pos", "detector_params.j_th"}
    assert 0.0 <= run["values"]["controllers.ftc1.params.ka_pos"] <= 1.0
    for key in ("test_rmse_before", "test_rmse_baseline"):
        assert rec[key]["mean"] > 0.0
    assert run["test_rmse_after"]["mean"] > 0.0
    assert "held-out" in res.output


def test_bad_path_in_a_scenario_tuning_is_exit_2(tmp_path):
    bad = {
        **FTC1,
        "scenario": {
            **FTC1["scenario"],
            "params": [
                {"path": "controllers.ftc1.params.kaa", "initial": 0.3, "lower": 0.0, "upper": 1.0}
            ],
        },
    }
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(bad), encoding="utf-8")
    res = CliRunner().invoke(app, ["tune", str(f), "--executor", "serial"])
    assert res.exit_code == 2 and "kaa" in res.output


def test_full_model_tuning_lowers_cost_4_30(tmp_path):
    torque = [{"order": 1, "cutoff_rad_s": 1.0, "variance": 0.1}] * 3
    full = {"duration_s": 2.0, "signal_seed": 4, "torque_disturbance": torque}
    spec = {"name": "bs", "problem": "full_backstepping", "max_iter": 3, "full": full}
    f = tmp_path / "bs.yaml"
    f.write_text(yaml.safe_dump(spec), encoding="utf-8")
    out = tmp_path / "bs.json"
    res = CliRunner().invoke(app, ["tune", str(f), "--executor", "serial", "--json", str(out)])
    assert res.exit_code == 0, res.output
    rec = json.loads(out.read_text())
    assert rec["runs"][0]["J"] < 0.9 * rec["initial_J"]
    assert len(rec["runs"][0]["values"]) == 12


def test_process_pool_finds_the_same_optimum_as_in_process():
    """The parallel gradient and line-search batches are order-independent: bit-identical."""
    prob = PDTuning(duration_s=1.0)
    runs = []
    for ex in (SerialExecutor(), LocalExecutor(2)):
        with ex:
            obj = ReducedObjective(prob, ex)
            runs.append(polak_ribiere(obj, [1.5] * 8, fd_gradient(obj, 1e-6), max_iter=4))
    assert np.array_equal(runs[0].x, runs[1].x) and runs[0].fun == runs[1].fun
