"""Other effects (drag, lag, latency, ceiling, drift, altimeter GE bias): hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plugins.base import RotorGeometry
from plugins.effects import EFFECTS

BEBOP = RotorGeometry(rotor_radius_m=0.0762, arm_length_m=0.12)
R = 0.0762


def effect(name: str, **params):
    return EFFECTS.create(name, geometry=BEBOP, **params)


def test_ceiling_hand_values():
    ceiling = effect("ceiling", coefficient=3.0)
    # clearance 2R: (R / (3 * 2R))^2 = 1/36 -> 36/35; clearance R: 1/9 -> 9/8
    assert np.allclose(ceiling.thrust_ratio([2 * R, R]), [36 / 35, 9 / 8], rtol=1e-12)
    # clamped below 2R/c = 0.0508 m: ratio 4/3; no ceiling (inf) -> 1
    assert np.allclose(ceiling.thrust_ratio([0.0, 2 * R / 3, np.inf]), [4 / 3, 4 / 3, 1.0])
    # c = 4 is eq. (3.2): 1 / (1 - 1/16) at clearance R
    assert effect("ceiling", coefficient=4.0).thrust_ratio(R) == pytest.approx(16 / 15)


def test_thrust_drift_hand_values():
    drift = effect("thrust_drift", rate_per_s=1e-3)
    # 1 - 1e-3 * [0, 100, 300] = [1, 0.9, 0.7]; 1000 s floors at 0.5; negative t -> 1
    assert np.allclose(drift.scale([-5.0, 0.0, 100.0, 300.0, 1000.0]), [1, 1, 0.9, 0.7, 0.5])


def test_linear_and_quadratic_drag_hand_values():
    v = np.array([3.0, 0.0, -4.0])  # |v| = 5 m/s
    assert np.allclose(effect("linear_drag", coefficient=0.2).force_n(v), [-0.6, 0.0, 0.8])
    # -0.05 * 5 * v = -0.25 v
    assert np.allclose(effect("quadratic_drag", coefficient=0.05).force_n(v), [-0.75, 0.0, 1.0])
    many = effect("quadratic_drag").force_n(np.tile(v, (4, 1)))
    assert many.shape == (4, 3)
    with pytest.raises(ValueError, match="shape"):
        effect("linear_drag").force_n([1.0, 2.0])


def test_actuator_lag_hand_values_and_step_size_independence():
    lag = effect("actuator_lag", tau_s=0.1)
    lag.reset(np.zeros(4))
    y = lag.step(np.ones(4), 0.1)
    # one time constant: 1 - e^-1 = 0.6321206
    assert np.allclose(y, 1.0 - math.exp(-1.0))
    # exact discretisation: ten 0.01 s steps equal one 0.1 s step
    fine = effect("actuator_lag", tau_s=0.1)
    fine.reset(np.zeros(4))
    for _ in range(10):
        y_fine = fine.step(np.ones(4), 0.01)
    assert np.allclose(y_fine, y, rtol=1e-12)
    passthrough = effect("actuator_lag", tau_s=0.0)
    passthrough.reset(0.0)
    assert passthrough.step(0.7, 0.01) == pytest.approx(0.7)
    with pytest.raises(RuntimeError, match="reset"):
        effect("actuator_lag").step(1.0, 0.01)


def test_latency_with_variable_sample_spacing():
    delay = effect("latency", delay_s=0.1)
    delay.reset()
    times = [0.0, 0.03, 0.05, 0.12, 0.16, 0.30]
    seen = [delay.step(t, f"x{t}") for t in times]
    # at t: newest sample taken at or before t - 0.1; before that, the oldest sample
    # 0.0 -> x0.0; 0.03 -> x0.0; 0.05 -> x0.0; 0.12 -> (<= 0.02) x0.0;
    # 0.16 -> (<= 0.06) x0.05; 0.30 -> (<= 0.20) x0.16
    assert seen == ["x0.0", "x0.0", "x0.0", "x0.0", "x0.05", "x0.16"]
    with pytest.raises(ValueError, match="backwards"):
        delay.step(0.2, "late")
    zero = effect("latency", delay_s=0.0)
    zero.reset()
    assert [zero.step(t, t) for t in (0.0, 0.01, 0.05)] == [0.0, 0.01, 0.05]


def test_altimeter_ge_bias_hand_values():
    bias = effect("altimeter_ge_bias", amplitude_m=0.1, decay_z_over_r=1.0)
    # -0.1 exp(-z / 0.3048): z = 0 -> -0.1; z = 0.3048 -> -0.1 e^-1 = -0.0367879
    assert np.allclose(bias.bias_m([0.0, 0.3048, -1.0]), [-0.1, -0.0367879, -0.1], atol=1e-7)


@pytest.mark.parametrize("name", EFFECTS.names())
def test_effect_contract(name):
    cls = EFFECTS[name]
    assert cls.family in {
        "ceiling_effect",
        "thrust_scale_drift",
        "drag",
        "actuator_lag",
        "latency",
        "altimeter_ground_effect",
    }
    for pname, spec in cls.parameters.items():
        assert spec.lower <= spec.default <= spec.upper
        with pytest.raises(ValueError, match=pname):
            cls(BEBOP, **{pname: spec.upper + 1.0})
    with pytest.raises(ValueError, match="unknown parameter"):
        cls(BEBOP, not_a_parameter=1.0)


def test_motor_slew_clips_fast_changes_only_and_its_series_matches_its_steps():
    slew = EFFECTS.create("motor_slew", geometry=BEBOP, hover_thrust_n=2.0, rate_per_s=5.0)
    assert slew.max_rate_n_s == pytest.approx(10.0)  # 5 hover thrusts of 2 N per second
    slew.reset([2.0, 2.0])
    # 0.1 s: at most 1 N; a 3 N jump is clipped, a 0.5 N one passes
    assert np.allclose(slew.step([5.0, 2.5], 0.1), [3.0, 2.5])
    assert np.allclose(slew.step([5.0, 2.5], 0.1), [4.0, 2.5])
    u = 2.0 + np.r_[np.zeros(5), 3.0 * np.ones(10), np.linspace(3.0, 3.2, 10)]
    series = slew.limit(u, 0.05)
    slew.reset([u[0]])
    stepped = [float(slew.step([x], 0.05)[0]) for x in u]
    assert np.allclose(series, stepped)
    assert np.max(np.abs(np.diff(series))) <= 0.5 + 1e-12  # 10 N/s x 0.05 s
    assert series[-1] == pytest.approx(u[-1])  # slow ramps pass untouched
    with pytest.raises(ValueError):
        effect("motor_slew", rate_per_s=0.0)
