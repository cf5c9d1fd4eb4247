"""The 6-DOF simulated vehicle flown through its public API (inner loops, GE, faults, contact)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from core.settings import load_settings
from plugins.base import RotorGeometry
from plugins.effects import EFFECTS
from plugins.ground_effect import GROUND_EFFECTS
from sitl.reduced_z import ReducedZVehicle
from sitl.vehicle import SimVehicle, make_vehicle

NO_FAULT = {"altimeter.fault.name": "none"}


def vehicle(seed: int = 0, **overrides: Any) -> SimVehicle:
    settings = load_settings(overrides={**NO_FAULT, **overrides})
    return SimVehicle.from_settings(settings, seed)


def fly(v: SimVehicle, seconds: float, every_s: float = 0.01) -> np.ndarray:
    """Step ``seconds`` and return rows (t, pos(3), vel(3), rates(3), tilt_deg) every_s."""
    rows = []
    n = round(every_s / v.dt_s)
    for _ in range(round(seconds / every_s)):
        v.step(n)
        s = v.truth
        tilt = math.degrees(math.acos(min(1.0, v.body.tilt_cos())))
        rows.append([s.t_s, *s.pos_m, *s.vel_m_s, *s.rates_body_rad_s, tilt])
    return np.array(rows)


def test_starts_resting_disarmed_on_the_floor() -> None:
    v = vehicle()
    v.step(500)
    s = v.truth
    assert not v.armed and v.on_ground
    assert s.pos_m == pytest.approx([0.0, 0.0, 0.05])
    assert v.t_s == pytest.approx(0.5)
    assert v.imu.accel_body_m_s2[2] == pytest.approx(9.81, abs=0.3)
    assert v.range_m == pytest.approx(0.05)


@pytest.mark.parametrize("altitude_m", [1.0, 0.2])  # 0.2 m: deep in ground effect
def test_hover_holds_altitude(altitude_m: float) -> None:
    v = vehicle()
    v.hover_at((0.0, 0.0, altitude_m))
    rows = fly(v, 5.0)
    assert np.abs(rows[:, 3] - altitude_m).max() < 0.01
    # rms velocity [m/s]; the vertical part is driven by the 2 mm altimeter noise, which the
    # 100 Hz PI differentiates (about 0.28 m/s of noise on d/dt y_r)
    assert np.sqrt(np.mean(rows[:, 4:7] ** 2, axis=0)).max() < 0.02
    assert rows[:, 10].max() < 1.0  # tilt [deg]


def test_free_fall_matches_g() -> None:
    v = vehicle(**{"vehicle.motor_time_constant_s": 0.0})
    v.hover_at((0.0, 0.0, 3.0))
    v.disarm(forced=True)
    v.step(1)  # rotor thrust drops to zero over this step
    z0, vz0, t0 = v.truth.pos_m[2], v.truth.vel_m_s[2], v.t_s
    v.step(500)
    t = v.t_s - t0
    assert v.truth.vel_m_s[2] == pytest.approx(vz0 - 9.81 * t, abs=1e-9)
    assert v.truth.pos_m[2] == pytest.approx(z0 + vz0 * t - 0.5 * 9.81 * t * t, abs=1e-9)
    assert np.abs(v.imu.accel_body_m_s2).max() < 0.3  # free fall: no specific force


def test_disarm_in_the_air_needs_force() -> None:
    v = vehicle()
    v.hover_at((0.0, 0.0, 1.0))
    with pytest.raises(RuntimeError, match="forced"):
        v.disarm()
    assert v.armed


@pytest.mark.parametrize(
    "target",
    [(0.5, 0.0, 0.0), (0.0, -0.5, 0.0), (0.0, 0.0, 0.3), (0.0, 0.0, -0.3), (0.3, 0.3, 0.2)],
)
def test_velocity_target_is_reached(target: tuple[float, float, float]) -> None:
    v = vehicle()
    v.hover_at((0.0, 0.0, 3.0))
    v.set_velocity_target(np.array(target))
    rows = fly(v, 8.0)
    mean_vel = rows[-100:, 4:7].mean(axis=0)
    assert mean_vel == pytest.approx(target, abs=0.03)


def test_velocity_target_is_clipped_to_the_limits() -> None:
    v = vehicle(**{"inner_loop.max_vxy_m_s": 0.4, "inner_loop.max_vz_m_s": 0.2})
    v.hover_at((0.0, 0.0, 3.0))
    v.set_velocity_target((3.0, 4.0, -5.0))
    rows = fly(v, 8.0)
    assert rows[-100:, 4:7].mean(axis=0) == pytest.approx([0.24, 0.32, -0.2], abs=0.03)
    with pytest.raises(ValueError, match="finite"):
        v.set_velocity_target((math.nan, 0.0, 0.0))


@pytest.mark.parametrize("limit_deg", [5.0, 10.0])
def test_tilt_limit_is_respected(limit_deg: float) -> None:
    v = vehicle(**{"inner_loop.max_tilt_deg": limit_deg, "inner_loop.max_vxy_m_s": 3.0})
    v.hover_at((0.0, 0.0, 2.0))
    v.set_velocity_target((3.0, 1.0, 0.0))
    rows = fly(v, 2.0, every_s=0.001)
    assert rows[:, 10].max() <= limit_deg + 0.05
    assert rows[:, 10].max() >= limit_deg - 0.5  # the limit was the binding constraint


def test_yaw_rate_command() -> None:
    v = vehicle()
    v.hover_at((0.0, 0.0, 1.0))
    v.set_velocity_target((0.0, 0.0, 0.0), yaw_rate_rad_s=0.5)
    fly(v, 1.0)
    yaw0 = v.estimate.yaw_rad
    rows = fly(v, 1.0)
    assert rows[:, 9].mean() == pytest.approx(0.5, abs=0.01)
    assert v.estimate.yaw_rad - yaw0 == pytest.approx(0.5, abs=0.02)
    v.set_velocity_target((0.0, 0.0, 0.0), yaw_rate_rad_s=10.0)
    rows = fly(v, 1.0)
    assert rows[-50:, 9].mean() == pytest.approx(math.radians(90.0), abs=0.03)


TABLE_FRONT = {"x_min_m": 0.0, "x_max_m": 2.0, "y_min_m": -2.0, "y_max_m": 2.0, "height_m": 0.5}
TABLE_LEFT = {"x_min_m": -2.0, "x_max_m": 2.0, "y_min_m": 0.0, "y_max_m": 2.0, "height_m": 0.5}


@pytest.mark.parametrize(
    ("box", "pos", "over_table", "axis", "sign"),
    [
        # front rotors (0 front-left, 3 front-right) over the table: nose pitches up (-y, FLU)
        (TABLE_FRONT, (-0.01, 0.0, 0.7), (0, 3), 1, -1.0),
        # left rotors (0 front-left, 1 rear-left) over the table: left side rolls up (+x)
        (TABLE_LEFT, (0.0, -0.01, 0.7), (0, 1), 0, 1.0),
    ],
)
def test_partial_ground_effect_over_a_table_edge_tilts_away(
    box: dict[str, float], pos: tuple[float, float, float], over_table: tuple[int, int],
    axis: int, sign: float,
) -> None:  # fmt: skip
    v = vehicle(**{"world.boxes": [box], "ground_effect.name": "thesis"})
    v.hover_at(pos)
    v.step(2)  # before the rate loop can react much
    ratios = v.ground_effect_ratios
    others = [i for i in range(4) if i not in over_table]
    assert min(ratios[i] for i in over_table) > 1.1 > max(ratios[i] for i in others) > 1.0
    rates = v.truth.rates_body_rad_s
    assert sign * rates[axis] > 1e-2
    assert abs(rates[1 - axis]) < 0.02 * abs(rates[axis])  # only gyro noise acts across
    # The autopilot holds the attitude; the tilted thrust pushes it off the table edge.
    rows = fly(v, 2.0)
    assert rows[:, 10].max() < 3.0
    away = 1 - axis  # front table: pushed back (-x); left table: pushed right (-y)
    assert rows[-1, 1 + away] - pos[away] < -0.02


def test_no_torque_over_a_flat_floor() -> None:
    quiet = {"vehicle.imu_gyro_noise_rad_s": 0.0, "inner_loop.flow_vel_noise_m_s": 0.0}
    v = vehicle(**{"ground_effect.name": "thesis", **quiet})
    v.hover_at((0.0, 0.0, 0.2))
    v.step(20)
    assert len(set(v.ground_effect_ratios)) == 1 and v.ground_effect_ratios[0] > 1.1
    assert np.abs(v.truth.rates_body_rad_s).max() == 0.0


def fault_override(delta_m: float) -> dict[str, Any]:
    return {
        "altimeter.fault.name": "scheduled",
        "altimeter.fault.params": {
            "windows_s": [[1.0, 3.0]],
            "low_m": delta_m,
            "high_m": delta_m,
            "sample_period_s": 2.0,
        },
        "altimeter.noise_m": 0.0,
    }


@pytest.mark.parametrize("delta_m", [0.1, -0.1])
def test_vehicle_moves_opposite_to_an_altimeter_fault(delta_m: float) -> None:
    v = vehicle(**fault_override(delta_m))
    v.hover_at((0.0, 0.0, 1.0))
    rows = fly(v, 3.0)
    z = dict(zip(np.round(rows[:, 0], 3), rows[:, 3], strict=True))
    moved = z[3.0] - z[1.0]
    assert -moved / delta_m > 0.6  # obeys the faulty altimeter: most of -delta within 2 s
    est = v.estimate  # from the last inner-loop tick, 10 ms ago
    assert est.t_s == pytest.approx(v.t_s - 0.01)
    assert est.pos_m[2] == pytest.approx(v.truth.pos_m[2] + delta_m, abs=2e-3)


def test_lands_rests_and_takes_off_again() -> None:
    v = vehicle()
    v.hover_at((0.0, 0.0, 0.5))
    v.set_velocity_target((0.0, 0.0, -0.5))
    rows = fly(v, 3.0, every_s=0.001)
    assert rows[:, 3].min() >= 0.05 - 1e-12
    assert v.on_ground and v.truth.pos_m[2] == 0.05
    assert np.all(v.truth.vel_m_s == 0.0)
    v.disarm()
    v.step(200)
    assert v.on_ground and max(v.truth.motor_thrust_n) < 0.01
    v.arm()
    v.set_velocity_target((0.0, 0.0, 0.5))
    fly(v, 2.0)
    assert not v.on_ground and v.truth.pos_m[2] > 0.8


def takeoff_height_after(seconds_landed: float, seconds_climbing: float) -> float:
    v = vehicle()
    v.arm()
    v.set_velocity_target((0.5, 0.2, -0.5))  # pushes into the ground and sideways
    fly(v, seconds_landed)
    v.set_velocity_target((0.0, 0.0, 0.5))
    fly(v, seconds_climbing)
    return float(v.truth.pos_m[2])


def test_armed_on_the_ground_idles_in_ground_effect() -> None:
    v = vehicle()
    v.arm()
    rows = fly(v, 3.0, every_s=0.001)
    assert v.on_ground and rows[:, 3].max() == 0.05
    assert max(v.truth.motor_thrust_n) < 0.05 * 0.5 * 9.81


def test_nothing_winds_up_while_landed() -> None:
    fresh = takeoff_height_after(0.01, 1.0)
    assert fresh > 0.25
    assert takeoff_height_after(5.0, 1.0) == pytest.approx(fresh, abs=0.01)


def test_lands_on_a_table() -> None:
    table = {"x_min_m": -1.0, "x_max_m": 1.0, "y_min_m": -1.0, "y_max_m": 1.0, "height_m": 0.7}
    v = vehicle(**{"world.boxes": [table]})
    v.hover_at((0.0, 0.0, 1.2))
    v.step(10)
    assert v.range_m == pytest.approx(0.5, abs=0.01)
    v.set_velocity_target((0.0, 0.0, -0.5))
    fly(v, 3.0)
    assert v.on_ground and v.truth.pos_m[2] == pytest.approx(0.75)


def run_record(seed: int) -> tuple[np.ndarray, np.ndarray]:
    settings = load_settings(overrides={"altimeter.fault.name": "stochastic_ge"})
    v = SimVehicle.from_settings(settings, seed)
    v.hover_at((0.0, 0.0, 0.3))
    v.set_velocity_target((0.2, -0.1, 0.0), yaw_rate_rad_s=0.2)
    rows = fly(v, 3.0)
    imu = v.imu
    tail = np.array([*imu.accel_body_m_s2, *imu.gyro_body_rad_s, *v.estimate.pos_m])
    return np.hstack([rows.ravel(), tail]), v.altimeter.truth.arrays()["delta_m"]


def test_same_seed_gives_bit_identical_history() -> None:
    a, da = run_record(7)
    b, db = run_record(7)
    c, _ = run_record(8)
    assert np.array_equal(a, b) and np.array_equal(da, db)
    assert not np.array_equal(a, c)


def test_drag_needs_a_steady_tilt_and_the_imu_feels_it() -> None:
    """With F = -c v, flying level at v takes tan(tilt) = c v / (m g); the accelerometer then
    reads the specific force of an unaccelerated body, |f| = g (thrust alone would be g/cos)."""
    drag = [{"name": "linear_drag", "params": {"coefficient": 1.0}}]
    v = vehicle(effects=drag, **{"inner_loop.ki_vxy": 2.0})
    v.hover_at((0.0, 0.0, 2.0))
    v.set_velocity_target((1.0, 0.0, 0.0))
    fly(v, 7.0)
    rows, accel = [], []
    for _ in range(100):
        rows.append(fly(v, 0.01)[-1])
        accel.append(np.linalg.norm(v.imu.accel_body_m_s2))
    rows_a = np.array(rows)
    assert rows_a[:, 4].mean() == pytest.approx(1.0, abs=0.03)
    expected = math.degrees(math.atan(1.0 * 1.0 / (0.5 * 9.81)))
    assert rows_a[:, 10].mean() == pytest.approx(expected, abs=0.3)
    assert np.mean(accel) == pytest.approx(9.81, abs=0.05)  # g / cos(tilt) would be 10.01


def test_ceiling_raises_thrust_near_it_and_requires_a_ceiling() -> None:
    geometry = RotorGeometry(rotor_radius_m=0.0762, arm_length_m=0.12)
    ceiling = EFFECTS.create("ceiling", geometry=geometry).thrust_ratio([0.15])[0]
    ground = GROUND_EFFECTS.create("thesis", geometry=geometry).thrust_ratio([1.85])[0]
    assert ceiling > 1.02
    v = vehicle(**{"world.ceiling_m": 2.0}, effects=[{"name": "ceiling", "params": {}}])
    v.hover_at((0.0, 0.0, 1.85))
    v.step(1)  # level, at rest: every hub 0.15 m below the ceiling
    assert v.ground_effect_ratios == pytest.approx([ceiling * ground] * 4, rel=1e-12)
    with pytest.raises(ValueError, match="ceiling_m"):
        vehicle(effects=[{"name": "ceiling", "params": {}}])
    with pytest.raises(ValueError, match=r"altimeter\.fault"):
        vehicle(effects=[{"name": "altimeter_ge_bias", "params": {}}])


def test_loop_rates_must_divide_the_physics_step() -> None:
    with pytest.raises(ValueError, match="attitude_rate_hz"):
        vehicle(**{"inner_loop.attitude_rate_hz": 300.0})


def test_make_vehicle_picks_the_dynamics() -> None:
    assert isinstance(make_vehicle(load_settings(), 0), SimVehicle)
    reduced = make_vehicle(load_settings(overrides={"vehicle.dynamics": "reduced_z"}), 0)
    assert isinstance(reduced, ReducedZVehicle)


def test_thrust_drift_scales_every_rotor() -> None:
    drift = [{"name": "thrust_drift", "params": {"rate_per_s": 0.01}}]
    plain, drifting = vehicle(), vehicle(effects=drift)
    for v in (plain, drifting):
        v.hover_at((0.0, 0.0, 1.0))
        v.step(1000)
    t = drifting.t_s - drifting.dt_s  # the ratios were computed at the start of the last step
    ratio = np.array(drifting.ground_effect_ratios) / np.array(plain.ground_effect_ratios)
    assert ratio == pytest.approx([1.0 - 0.01 * t] * 4, rel=2e-4)  # heights differ slightly
    assert drifting.truth.pos_m[2] == pytest.approx(1.0, abs=0.02)  # the PI makes up for it


def test_latency_delays_the_altimeter_the_autopilot_uses() -> None:
    latency = [{"name": "latency", "params": {"delay_s": 0.1}}]
    v = vehicle(effects=latency, **fault_override(0.1))
    v.hover_at((0.0, 0.0, 1.0))  # the fault starts at t = 1 s
    v.step(1050)
    z_at_1_05 = v.truth.pos_m[2]
    v.step(10)  # the tick at 1.05 s used the reading taken at 0.95 s
    assert v.estimate.pos_m[2] == pytest.approx(z_at_1_05, abs=2e-3)
    v.step(100)  # the tick at 1.15 s uses the reading taken at 1.05 s
    assert v.estimate.pos_m[2] == pytest.approx(z_at_1_05 + 0.1, abs=1e-9)


def liftoff_time_s(effects: list[dict[str, Any]]) -> float:
    v = vehicle(effects=effects)
    v.arm()
    v.set_velocity_target((0.0, 0.0, 0.5))
    while v.on_ground:
        v.step(1)
    return v.t_s


def test_actuator_lag_delays_the_response() -> None:
    lag = [{"name": "actuator_lag", "params": {"tau_s": 0.1}}]
    assert liftoff_time_s(lag) > liftoff_time_s([]) + 0.05
