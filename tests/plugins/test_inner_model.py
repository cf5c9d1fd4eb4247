"""The inner-model fault cancellation law (``inner_model``, beyond the thesis)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gcs.scenarios import bebop_hover
from lab.sim.runner import run_scenario
from plugins.base import NO_DETECTION, AltitudeMeasurements, Detection, OuterLoop, Reference
from plugins.controllers import CONTROLLERS
from plugins.controllers.inner_model import (
    CommandHistory,
    DelayedModelBank,
    InnerLoopModel,
    InnerModelFTC,
)


def meas(t: float, y_i: float, y_v: float = 0.5) -> AltitudeMeasurements:
    return AltitudeMeasurements(t_s=t, y_r_m=y_v, y_i_m_s=y_i, y_v_m=y_v, t_v_s=t)


def test_inner_loop_model_tracks_a_step_like_the_pi_after_its_delay():
    commands = CommandHistory(keep_s=2.0)
    commands.append(0.0, 0.2)
    model = InnerLoopModel(kp2=10.0, ki2=10.0, period_s=0.01)
    late = InnerLoopModel(kp2=10.0, ki2=10.0, period_s=0.01, delay_s=0.3)
    speeds = [model.advance(commands, 0.025 * k) for k in range(1, 81)]  # 2 s, 25 ms slices
    assert 0.0 < speeds[0] < 0.12 and speeds[-1] == pytest.approx(0.2, abs=0.01)
    assert late.advance(commands, 0.29) == 0.0 and late.advance(commands, 0.4) > 0.0
    with pytest.raises(ValueError, match="kp2"):
        InnerLoopModel(kp2=0.0, ki2=10.0, period_s=0.01)


def test_the_model_bank_finds_the_command_delay_of_the_vehicle():
    commands = CommandHistory(keep_s=2.0)
    vehicle = InnerLoopModel(kp2=10.0, ki2=10.0, period_s=0.01, delay_s=0.3)
    bank = DelayedModelBank(10.0, 10.0, 0.01, (0.0, 0.1, 0.2, 0.3, 0.4), memory_s=2.0)
    for k in range(1, 200):
        t = 0.05 * k
        commands.append(t - 0.05, 0.3 * math.sin(2.0 * t))
        bank.advance(commands, t, vehicle.advance(commands, t), 0.05, learn=True)
    assert bank.delay_s == pytest.approx(0.3) and bank.rms_error_m_s < 1e-6


FLAG = Detection(fault=True, j=1.0, residual=(0.0, 0.0), delta_m=0.0, delta_rate_m_s=0.0)


def fly_fault_ramp(law: OuterLoop, seconds: float = 4.0, dt: float = 0.05) -> np.ndarray:
    """A vehicle whose inner PI (kp2 = ki2 = 10, 10 ms) tracks v_ref - d/dt delta, delta
    ramping 0 -> 0.1 m over 0.5 s from t = 0.5 s; vision and y_i exact. Returns z - z_ref."""
    ref, z, v, integral, errors = Reference(z_m=0.5), 0.5, 0.0, 0.0, []
    law.reset()
    for k in range(round(seconds / dt)):
        t = k * dt
        flagged = 0.6 <= t < 1.5  # the detector's flag, a little after the fault starts
        u = law.update(meas(t, v, z), ref, FLAG if flagged else NO_DETECTION)
        for j in range(5):
            rate = 0.2 if 0.5 <= t + 0.01 * j < 1.0 else 0.0  # d/dt delta [m/s]
            err = u - (v + rate)
            integral += 10.0 * err * 0.01
            v += (10.0 * err + integral) * 0.01
            z += v * 0.01
        errors.append(z - 0.5)
    return np.array(errors)


def test_the_fault_displacement_is_cancelled_where_pd_lets_the_vehicle_sink():
    pd = fly_fault_ramp(CONTROLLERS.create("pd", kp1=0.6, kd1=0.2))
    law = fly_fault_ramp(InnerModelFTC(kp1=0.6, kd1=0.2, anchor_s=100.0))
    assert pd.min() < -0.07  # PD: the vehicle sinks by most of the 0.1 m fault
    assert law.min() > -0.03 and abs(law[-1]) < 0.01


def test_saturation_gives_the_compensation_first():
    law = InnerModelFTC(kp1=1.0, kd1=0.1, max_vz_m_s=0.5, max_comp_m_s=0.3, anchor_s=100.0)
    ref = Reference(z_m=0.0)  # PD asks for far below -0.5 from 2 m
    law.update(meas(0.0, 0.0, 2.0), ref, NO_DETECTION)
    u = law.update(meas(0.05, -1.0, 2.0), ref, NO_DETECTION)
    assert u == pytest.approx(0.3 + (-0.5 - 0.3))  # c = +0.3 (clipped), PD gets -0.8


def test_gated_law_injects_only_while_the_detector_flags():
    law = CONTROLLERS.create("inner_model", gated=True, anchor_s=100.0)
    ref = Reference(z_m=0.5)
    flag = Detection(fault=True, j=1.0, residual=(0.0, 0.0), delta_m=0.0, delta_rate_m_s=0.0)
    law.update(meas(0.0, 0.0), ref, NO_DETECTION)
    quiet = law.update(meas(0.05, -0.1), ref, NO_DETECTION)
    law.update(meas(0.10, -0.1), ref, NO_DETECTION)
    flagged = law.update(meas(0.15, -0.1), ref, flag)
    assert quiet == pytest.approx(0.1 * 0.1)  # kd1 only
    assert flagged > quiet + 0.05


def test_inner_model_beats_pd_and_ftc1_on_the_table_5_5_setup():
    """Reduced z model, bebop-hover, 4 seeds (measured over 10: PD 0.0336, FTC 1 0.0265,
    inner_model 0.0172)."""
    spec = bebop_hover()
    rmse = {
        c: np.mean([run_scenario(spec, c, seed=s).metrics.rmse_m for s in range(4)])
        for c in ("pd", "ftc1", "inner_model")
    }
    assert rmse["inner_model"] < 0.7 * rmse["pd"]
    assert rmse["inner_model"] < 0.85 * rmse["ftc1"]


def test_the_twin_delays_commands_and_the_law_stays_stable_with_the_delay():
    """``command_delay_s``: the vehicle obeys each command 0.3 s late (the first descent
    after t = 0 starts later); inner_model identifies the delay and still beats PD."""
    spec = bebop_hover()
    late = dataclasses.replace(spec, command_delay_s=0.3)

    def first_descent_s(r) -> float:
        s = r.series
        return float(s["t"][np.argmax(s["truth_vz"] < -0.05)])

    assert (
        first_descent_s(run_scenario(late, "pd", seed=0))
        >= first_descent_s(run_scenario(spec, "pd", seed=0)) + 0.25
    )
    rmse = {c: run_scenario(late, c, seed=1).metrics.rmse_m for c in ("pd", "inner_model")}
    assert rmse["inner_model"] < rmse["pd"]
