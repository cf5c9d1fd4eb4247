"""The 6-DOF vehicle passes its rotor wash to the GE altimeter fault: none while parked."""

from __future__ import annotations

import numpy as np

from core.settings import load_settings
from plugins.effects.altimeter_ge_bias import ge_bias_m
from sitl.vehicle import WASH_LAG_S, SimVehicle

STOCHASTIC = {"altimeter.fault.name": "stochastic_ge"}


def test_a_parked_disarmed_vehicle_has_no_ge_altimeter_fault() -> None:
    v = SimVehicle.from_settings(load_settings(overrides=STOCHASTIC), 3)
    v.step(round(60.0 / v.dt_s))
    assert v.on_ground and not v.armed
    assert v.thrust_over_weight == 0.0
    assert np.all(v.altimeter.truth.arrays()["delta_m"] == 0.0)


def test_the_fault_comes_with_the_wash_in_hover() -> None:
    v = SimVehicle.from_settings(load_settings(overrides=STOCHASTIC), 3)
    v.hover_at((0.0, 0.0, 0.3))
    v.step(round(60.0 / v.dt_s))
    assert abs(v.thrust_over_weight - 1.0) < 0.5
    assert np.abs(v.altimeter.truth.arrays()["delta_m"]).max() > 0.02


def test_the_wash_lags_the_thrust() -> None:
    """Motors stopped in hover: the thrust is gone within 0.05 s, the ge_bias fault fades over
    WASH_LAG_S (first order)."""
    v = SimVehicle.from_settings(load_settings(overrides={"altimeter.fault.name": "ge_bias"}), 3)
    v.hover_at((0.0, 0.0, 0.3))
    v.disarm(forced=True)
    v.step(round(0.2 * WASH_LAG_S / v.dt_s))
    assert v.thrust_over_weight < 0.05
    full = ge_bias_m(v.body.pz, v.altimeter.rotor_radius_m, 0.1, 1.0)  # the bias in hover
    wash = v.altimeter.truth.delta_m[-1] / full
    assert 0.7 < wash < 0.9  # ~exp(-0.2) = 0.82 behind the motors' own spin-down
