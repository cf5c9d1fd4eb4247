"""table-pass (thesis 5.3 / 6.3): the range jump makes an uncorrected vehicle climb; the
gated compensation prevents it."""

import dataclasses

import numpy as np
import pytest
from typer.testing import CliRunner

from core.settings import load_settings
from gcs.control.table_pass_laws import make_law
from gcs.ge_vision.table_cases import CASE_6_3
from lab.cli import app
from lab.ge_vision.table_pass import run_table_pass
from plugins.controllers.jump_comp import JumpCompensation

FAST_6_3 = dataclasses.replace(CASE_6_3, speed_m_s=0.2, table_length_m=1.0)


def test_uncorrected_climbs_by_the_table_height():
    r = run_table_pass(FAST_6_3, "uncorrected", seed=0)
    assert 0.9 < r.climb_m < 1.3


def test_pd_on_vision_limits_and_residual_ftc_prevents_the_climb_and_the_exit_dip():
    pd = run_table_pass(FAST_6_3, "pd", seed=0)
    ftc = run_table_pass(FAST_6_3, "ftc-residual", seed=0)
    assert pd.climb_m < 0.6
    assert ftc.climb_m < 0.25 and ftc.rmse_m < pd.rmse_m
    assert ftc.exit_dip_m < 0.08 < pd.exit_dip_m  # the release at the far edge: no dip


def test_same_seed_same_series():
    a = run_table_pass(FAST_6_3, "ftc-residual", seed=3)
    b = run_table_pass(FAST_6_3, "ftc-residual", seed=3)
    np.testing.assert_array_equal(a.series["z"], b.series["z"])


def fly_comp(
    comp: JumpCompensation,
    r1: list[float],
    gate: bool = True,
    push: float = 0.0,
    dt: float = 0.05,
    t0: float = 0.0,
) -> float:
    """Feed r1 (one value per tick, a new altimeter sample every tick) from ``t0``; the time
    after the last tick."""
    t = t0
    for value in r1:
        comp.update(value, gate, t, t, push)
        t += dt
    return t


def settled_at(r1: float) -> JumpCompensation:
    """A compensation that has followed a jump of r1 from 0 to ``r1`` for 8 s (8 lags)."""
    comp = JumpCompensation(max_rate_m_s=5.0, inner_lag_s=1.0, early_push_m_s=0.12)
    fly_comp(comp, [0.0, 0.0] + [r1] * 160)
    assert comp.injected_m == pytest.approx(r1, abs=1e-3)
    return comp


def test_jump_compensation_follows_the_inner_loops_lag():
    """A step of r1 is injected through 1 / (1 + tau s) from half a sample interval before
    the sample that shows it (the inner PI's integral moves the vehicle so; its kp spike
    is lost in the rotors' saturation), under the rate limit."""
    comp = JumpCompensation(max_rate_m_s=0.8, inner_lag_s=1.0)
    fly_comp(comp, [0.0, 0.0])  # t = 0, 0.05: baseline
    rates = [comp.update(-1.0, True, t, t) for t in np.arange(0.1, 3.0, 0.05)]
    t_jump = 0.075  # half the 0.05 s sample interval before the sample at 0.1 s
    # due by the end of this tick (0.15 s): 1.44 m/s wanted, 0.8 m/s allowed; then 1 m / tau
    assert rates[0] == rates[1] == pytest.approx(-0.8)
    assert comp.injected_m == pytest.approx(-(1 - np.exp(-(2.95 - t_jump))), abs=0.01)
    assert all(abs(r) <= 0.8 + 1e-12 for r in rates)
    held = comp.injected_m
    comp.update(-1.0, False, 3.0, 2.95)  # gate off, no new sample: the goal is held
    assert comp.goal_m == pytest.approx(-1.0) and comp.injected_m < held


def test_each_command_aims_at_the_lag_one_smoothed_tick_ahead():
    """The command closes the deficit to where the lag will be when it ends, one tick (the
    ticks' running mean spacing) from now; ticks of jittered spacing (0.06 / 0.07 s, as 15 Hz
    frames on a 100 Hz clock) give a smooth decay, not a saw-tooth."""
    comp = JumpCompensation(max_rate_m_s=5.0, inner_lag_s=1.0)
    fly_comp(comp, [0.0, 0.0])  # t = 0, 0.05: baseline
    t_jump = 0.075
    rate = comp.update(-1.0, True, 0.1, 0.1)
    assert rate == pytest.approx(-(1 - np.exp(-(0.15 - t_jump))) / 0.05)
    comp = settled_at(-1.0)
    t, rates = 8.1, []
    for k in range(60):
        rates.append(comp.update(0.0, False, t, t))  # the release at the far edge
        t += (0.07, 0.07, 0.06)[k % 3]
    steps = np.diff(rates[3:])
    assert np.all(steps < 0.0)  # the release decays monotonically: no saw-tooth
    assert comp.injected_m == pytest.approx(-np.exp(-(t - 8.1 - 0.05)), abs=0.02)


def test_jump_compensation_is_released_when_r1_returns_with_the_gate_off():
    """Leaving the table: r1 goes back to 0 and the gate falls; the held -1 m is released
    through the same lag. r1 moving further away with the gate off is not followed."""
    comp = settled_at(-1.0)
    t = fly_comp(comp, [0.0] * 100, gate=False, t0=8.1)
    assert comp.injected_m == pytest.approx(0.0, abs=0.01)
    comp = settled_at(-1.0)
    fly_comp(comp, [-1.5] * 40, gate=False, t0=8.1)
    assert comp.injected_m == pytest.approx(-1.0, abs=1e-3)
    assert t > 8.1


def test_an_unexplained_push_starts_the_release_before_the_altimeter_shows_it():
    """Over the table (-1 m compensated) the vehicle is pushed down (y_i below the model by
    0.3 m/s): the release starts at once; when the push fades, or r1 shows no jump within
    ``confirm_s``, it is taken back, and a confirmed one carries on."""
    comp = settled_at(-1.0)
    rate = comp.update(-1.0, True, 8.1, 8.1, push_m_s=0.3)
    assert rate > 0.5 and comp.applied_m == 0.0  # released early, at the rate limit
    comp.update(-1.0, True, 8.15, 8.15, push_m_s=0.01)  # the push is gone: taken back
    assert comp.applied_m == pytest.approx(-1.0)
    comp = settled_at(-1.0)
    comp.update(-1.0, True, 8.1, 8.1, push_m_s=0.3)
    fly_comp(comp, [-1.0] * 6, push=0.3, t0=8.15)  # 0.3 s of push, no jump in r1 yet
    assert comp.applied_m == 0.0
    fly_comp(comp, [-1.0] * 2, push=0.3, t0=8.45)  # past confirm_s (0.35 s): taken back
    assert comp.applied_m == pytest.approx(-1.0)
    comp = settled_at(-1.0)
    comp.update(-1.0, True, 8.1, 8.1, push_m_s=0.3)
    fly_comp(comp, [0.0] * 100, push=0.0, t0=8.15)  # the altimeter shows it one tick later
    assert comp.applied_m == pytest.approx(0.0) and comp.injected_m == pytest.approx(0, abs=0.01)


def test_a_repeated_time_keeps_the_command_and_the_baseline():
    """Two steps stamped with the same time while the range jumps back: the second returns
    the rate in force and the release carries on."""
    comp = settled_at(-1.0)
    rate = comp.update(0.0, True, 8.1, 8.1)
    assert comp.update(0.0, True, 8.1, 8.1) == rate > 0.0
    fly_comp(comp, [0.0] * 100, t0=8.15)
    assert comp.injected_m == pytest.approx(0.0, abs=0.01)


def test_a_command_counts_for_the_time_it_was_in_force():
    """Two frames processed 10 ms apart (they arrived together): the first command was in
    force 10 ms, not a frame interval, so the second one asks for the rest."""
    comp = JumpCompensation(max_rate_m_s=5.0, inner_lag_s=1.0)
    fly_comp(comp, [0.0, 0.0])
    first = comp.update(-1.0, True, 0.1, 0.1, now_s=0.2)  # frames of 0.1 and 0.15 s ...
    second = comp.update(-1.0, True, 0.15, 0.1, now_s=0.21)  # ... processed 10 ms apart
    assert comp.injected_m == pytest.approx(first * 0.01)
    assert second < 0.5 * first < 0.0  # most of it is still to come (counted in advance: 8 %)


def test_a_growing_push_starts_a_new_jump_of_at_least_what_it_shows():
    """Before any jump: y_i above the model, growing 0.3 m/s in a tick (6 m/s^2, i.e. at
    least 0.6 m at ki2 = 10): a provisional -0.6 m goal until the altimeter shows the jump.
    A push below the threshold does nothing."""
    comp = settled_at(0.0)
    comp.update(0.0, False, 8.1, 8.1, push_m_s=-0.05)
    assert comp.applied_m == 0.0
    rate = comp.update(0.0, False, 8.15, 8.15, push_m_s=-0.35)
    assert comp.applied_m == pytest.approx(-0.6) and rate < -1.0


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


def test_the_law_takes_the_vehicles_inner_loop():
    """jump_comp's lag and push model come from the vehicle's inner PI (kp2 / ki2)."""
    inner = load_settings().inner_loop.model_copy(update={"kp_vz": 6.0, "ki_vz": 3.0})
    controller, _ = make_law("ftc-residual", inner_loop=inner)
    assert controller.comp.inner_lag_s == pytest.approx(2.0)
    assert (controller.model.kp2, controller.model.ki2) == (6.0, 3.0)
    with pytest.raises(ValueError, match="ki2"):
        make_law("ftc-residual", controller_params={"ki2": 0.0})
