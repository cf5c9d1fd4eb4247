"""Vertical velocity PI (eq. 5.23) and the reduced z-axis vehicle (eqs. 5.8/5.9 + 5.36)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.vehicle_settings import AltimeterSettings
from core.vertical_pi import VerticalVelocityPI
from plugins.base import RotorGeometry
from plugins.faults.scheduled import ScheduledFault
from plugins.ground_effect import GROUND_EFFECTS
from sitl.altimeter import Altimeter
from sitl.reduced_z import GroundEffectTable, ReducedZVehicle

GEOMETRY = RotorGeometry(rotor_radius_m=0.0762, arm_length_m=0.12)


def test_pi_law_by_hand():
    pi = VerticalVelocityPI(kp=10.0, ki=10.0)
    assert pi.update(0.2, 1.0, 0.01) == pytest.approx(10 * 0.2 + 10 * 0.2 * 0.01)
    # y_r rises 5 mm in 10 ms: d/dt y_r = 0.5 m/s
    u = pi.update(0.2, 1.005, 0.01)
    assert pi.vz_m_s == pytest.approx(0.5)
    assert u == pytest.approx(10 * (0.2 - 0.5) + 10 * (0.2 - 0.3) * 0.01)


def test_pi_clips_reference_and_output_with_anti_windup():
    pi = VerticalVelocityPI(kp=10.0, ki=10.0, max_vz_m_s=1.0, accel_min_m_s2=-9.81,
                            accel_max_m_s2=14.7)  # fmt: skip
    assert pi.update(5.0, 0.0, 0.01) == pytest.approx(10 * 1.0 + 0.1)  # v_ref clipped to 1
    assert pi.update(0.0, -0.1, 0.01) == 14.7  # 10 m/s down: saturated high
    frozen = pi.integral_m_s2
    pi.update(0.0, -0.2, 0.01)
    assert pi.integral_m_s2 == frozen  # error pushes further into saturation: frozen
    with pytest.raises(ValueError):
        VerticalVelocityPI(accel_min_m_s2=1.0, accel_max_m_s2=0.0)


def test_ground_effect_table_matches_the_plugin():
    model = GROUND_EFFECTS["thesis"](GEOMETRY)
    table = GroundEffectTable(model)
    z = np.linspace(0.0, 5.0, 9973)
    rel = np.abs(np.array([table.ratio(x) for x in z]) / model.thrust_ratio(z) - 1.0)
    kink = np.abs(z - 0.5 * 4 * 0.0762) < table.step_m  # the model's clamp at z = 0.5 R
    assert rel[~kink].max() < 1e-6 and rel.max() < 1e-4
    # eq. (5.36) at 0.5 m with R = 4 r
    assert table.ratio(0.5) == pytest.approx(1.0 / (1.0 - (4 * 0.0762) ** 2 / (16 * 0.25)))


def vehicle(delta_m: float = 0.0, z0: float = 1.0) -> ReducedZVehicle:
    fault = ScheduledFault(windows_s=[(1.0, 100.0)], low_m=delta_m, high_m=delta_m)
    alt = Altimeter(AltimeterSettings(noise_m=0.0), fault, 0.0762, np.random.default_rng(0))
    return ReducedZVehicle(
        altimeter=alt, inner=VerticalVelocityPI(), ground_effect=GROUND_EFFECTS["thesis"](GEOMETRY),
        z0_m=z0, mass_kg=0.5, max_thrust_n=2.5 * 0.5 * 9.81,
    )  # fmt: skip


def fly(v: ReducedZVehicle, seconds: float, vz_cmd: float = 0.0) -> None:
    for _ in range(round(seconds / v.inner_period_s)):
        v.sense()
        v.act(vz_cmd)


def test_trimmed_hover_in_ground_effect_stays_put():
    v = vehicle(z0=0.4)
    fly(v, 0.9)
    assert v.z_m == pytest.approx(0.4, abs=1e-9) and v.t_s == pytest.approx(0.9)
    assert v.thrust_n == pytest.approx(0.5 * 9.81 / GroundEffectTable(v.ge.model).ratio(0.4))


def test_velocity_command_is_tracked():
    v = vehicle(z0=1.0)
    fly(v, 0.9, vz_cmd=0.2)
    assert v.vz_m_s == pytest.approx(0.2, abs=0.01)


def test_upward_altimeter_fault_makes_the_vehicle_sink_by_the_fault():
    """The inner loop holds z + delta, so a +5 cm fault moves the vehicle ~5 cm down."""
    v = vehicle(delta_m=0.05, z0=1.0)
    fly(v, 8.0)
    assert v.z_m == pytest.approx(0.95, abs=2e-3)


def test_the_floor_stops_the_vehicle():
    v = vehicle(z0=0.3)
    fly(v, 3.0, vz_cmd=-1.0)
    assert v.z_m == 0.0 and v.vz_m_s >= 0.0 and math.isfinite(v.thrust_cmd)
