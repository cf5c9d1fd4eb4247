"""Real ArduCopter SITL on its own physics writes DataFlash logs that ``gcs diagnose`` reads
by itself (needs GEBRIDGE_ARDUCOPTER; runs the firmware in a loopback-only namespace)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from lab.diagnose.generators.ardupilot_sitl_cases import HOLD_S, Withheld, run_session
from lab.diagnose.generators.cases import GeneratorCase
from simgap.logs import load_log

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not os.environ.get("GEBRIDGE_ARDUCOPTER"),
        reason="GEBRIDGE_ARDUCOPTER unset: path of a built arducopter SITL binary",
    ),
]


@pytest.fixture(scope="module")
def firmware_bins(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    case = GeneratorCase("ardupilot-sitl", 0, "none", (), Withheld(), seed=3)
    return run_session(case, [[1.0, 0.6], [0.8, 0.5]], tmp_path_factory.mktemp("ac"))


def test_firmware_bin_columns_are_chosen_and_truth_is_sim2(firmware_bins: list[Path]) -> None:
    assert len(firmware_bins) == 2
    log = load_log(firmware_bins[0])
    chosen = log.columns_from
    assert chosen["truth"].startswith("SIM2.PD")
    assert chosen["alt"].startswith("XKF1[0].PD")
    assert chosen["thrust_cmd"].split()[0] in ("RATE.AOut", "CTUN.ThO")
    airborne = log["truth_z"] > 0.3
    dt = float(np.median(np.diff(log["t"])))
    assert airborne.sum() * dt > 2 * HOLD_S  # it flew both holds
    # the EKF height follows the true height (no withheld altimeter effect here)
    assert float(np.median(np.abs(log["alt"] - log["truth_z"])[airborne])) < 0.15
    hover = airborne & (np.abs(log["truth_vz"]) < 0.05)
    assert 0.2 < float(np.median(log["thrust_cmd"][hover])) < 0.6


def test_gcs_diagnose_on_bin_says_which_columns_and_truth(
    firmware_bins: list[Path], tmp_path: Path
) -> None:
    from lab.cli import app

    out = tmp_path / "d.json"
    vehicle = "mass_kg=3.0,rotor_radius_m=0.175,arm_length_m=0.175,n_rotors=4"
    result = CliRunner().invoke(
        app,
        ["diagnose", "--train", str(firmware_bins[0]), "--test", str(firmware_bins[1]),
         "--vehicle", vehicle, "--out", str(tmp_path / "rep"), "--json", str(out)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "truth from SIM2.PD" in result.output
    data = json.loads(out.read_text())
    assert all(c["truth"].startswith("SIM2.PD") for c in data["columns_from"].values())
    report = (tmp_path / "rep" / "report.md").read_text()
    assert "alt from XKF1[0].PD" in report
