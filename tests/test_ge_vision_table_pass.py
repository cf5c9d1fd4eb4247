"""table-pass (thesis 5.3 / 6.3): the range jump makes an uncorrected vehicle climb; the
gated compensation prevents it."""

import dataclasses

import numpy as np
import pytest
from typer.testing import CliRunner

from gcs.ge_vision.table_cases import CASE_6_3
from lab.cli import app
from lab.ge_vision.table_pass import run_table_pass
from plugins.controllers.jump_comp import JumpCompensation

FAST_6_3 = dataclasses.replace(CASE_6_3, speed_m_s=0.2, table_length_m=1.0)


def test_uncorrected_climbs_by_the_table_height():
    r = run_table_pass(FAST_6_3, "uncorrected", seed=0)
    assert 0.9 < r.climb_m < 1.3


def test_pd_on_vision_limits_and_residual_ftc_prevents_the_climb():
    pd = run_table_pass(FAST_6_3, "pd", seed=0)
    ftc = run_table_pass(FAST_6_3, "ftc-residual", seed=0)
    assert pd.climb_m < 0.6
    assert ftc.climb_m < 0.25 and ftc.rmse_m < pd.rmse_m


def test_same_seed_same_series():
    a = run_table_pass(FAST_6_3, "ftc-residual", seed=3)
    b = run_table_pass(FAST_6_3, "ftc-residual", seed=3)
    np.testing.assert_array_equal(a.series["z"], b.series["z"])


def test_jump_compensation_spreads_a_step_under_the_rate_limit():
    comp = JumpCompensation(max_rate_m_s=0.5)
    assert comp.update(0.0, True, 0.1) == 0.0  # first call sets the baseline
    out = [comp.update(-1.0, True, 0.1) for _ in range(25)]
    assert out[0] == pytest.approx(-0.5) and sum(out) * 0.1 == pytest.approx(-1.0)
    assert comp.update(-1.0, False, 0.1) == 0.0 and comp.injected_m == pytest.approx(-1.0)


def test_jump_compensation_is_released_when_r1_returns_with_the_gate_off():
    """Leaving the table: r1 goes back to 0 and the gate falls mid-way; the held -1 m is
    released (0.5 m per 0.1 s tick at 5 m/s) while the vehicle is below its reference, and
    not while it is above."""
    comp = JumpCompensation(max_rate_m_s=5.0)
    comp.update(0.0, True, 0.1)
    comp.update(-1.0, True, 0.1)
    comp.update(-1.0, True, 0.1)
    assert comp.injected_m == pytest.approx(-1.0)
    comp.update(-0.8, True, 0.1, error_m=0.05)  # r1 coming back, gate still on
    assert comp.injected_m == pytest.approx(-0.8)
    low = [comp.update(0.0, False, 0.1, error_m=0.1) for _ in range(3)]  # gate off, dipping
    assert low == pytest.approx([5.0, 3.0, 0.0]) and comp.injected_m == pytest.approx(0.0)
    for _ in range(3):
        comp.update(-1.0, True, 0.1)
    assert comp.update(0.0, False, 0.1, error_m=-0.05) == 0.0  # above the reference: hold
    assert comp.injected_m == pytest.approx(-1.0)


def test_bad_case_and_law_are_rejected():
    with pytest.raises(ValueError):
        dataclasses.replace(CASE_6_3, gap_m=2.0)
    with pytest.raises(ValueError, match="law"):
        run_table_pass(FAST_6_3, "magic", seed=0)


def test_cli_table_pass_prints_the_laws_and_rejects_unknown_ones():
    args = ["sim", "table-pass", "--case", "6.3", "--speed", "0.2"]
    res = CliRunner().invoke(app, [*args, "--law", "uncorrected", "--law", "ftc-cnn"])
    assert res.exit_code == 0, res.output
    assert "uncorrected" in res.output and "ftc-cnn" in res.output
    assert CliRunner().invoke(app, [*args, "--law", "magic"]).exit_code != 0
