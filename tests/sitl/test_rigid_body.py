"""RK4 rigid body, X-rotor wrench, exact motor lag and the saturating mixer."""

from __future__ import annotations

import math

import pytest

from core.vehicle_settings import VehicleSettings
from sitl.rigid_body import RigidBody, world_to_body
from sitl.rotors import RotorSet

G = 9.81
INERTIA = (2.2e-3, 2.3e-3, 4.0e-3)
ZERO4 = (0.0, 0.0, 0.0, 0.0)
NO_FORCE = (0.0, 0.0, 0.0)


def body(mass_kg: float = 0.5) -> RigidBody:
    return RigidBody(mass_kg, INERTIA, G)


def test_free_fall_is_exact_parabola() -> None:
    b = body()
    b.pz, b.vx = 10.0, 1.0
    for _ in range(1000):
        b.step(0.001, ZERO4, ZERO4, 1.0, 1.0, NO_FORCE)
    assert b.pz == pytest.approx(10.0 - 0.5 * G, abs=1e-9)
    assert b.vz == pytest.approx(-G, abs=1e-9)
    assert b.px == pytest.approx(1.0, abs=1e-12)


def test_thrust_along_tilted_body_axis_and_external_force() -> None:
    b = body(mass_kg=2.0)
    angle = math.radians(30.0)  # roll +30 deg: body +z leans towards world -y
    b.set_attitude(math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0)
    thrust = 20.0
    ext = (1.0, 0.0, 0.0)
    for _ in range(100):
        b.step(0.001, (thrust, 0.0, 0.0, 0.0), ZERO4, 1.0, 1.0, ext)
    t = 0.1
    assert b.vx == pytest.approx(ext[0] / 2.0 * t, rel=1e-9)
    assert b.vy == pytest.approx(-thrust * math.sin(angle) / 2.0 * t, rel=1e-9)
    assert b.vz == pytest.approx((thrust * math.cos(angle) / 2.0 - G) * t, rel=1e-9)


def test_lagged_rotor_thrust_integrates_exactly() -> None:
    """Rotors spinning up from 0 towards m g with lag tau: v(t) = -g tau (1 - exp(-t/tau))."""
    tau, dt = 0.02, 0.001
    r = RotorSet(VehicleSettings(mass_kg=1.0, motor_time_constant_s=tau))
    b = body(mass_kg=1.0)
    r.command_n[:] = [G / 4.0] * 4
    half, full = r.decays(dt)
    for _ in range(100):
        wrench_a, wrench_b = r.wrench_profile([1.0] * 4)
        b.step(dt, wrench_a, wrench_b, half, full, NO_FORCE)
        r.advance_motors(full)
    t = 0.1
    assert b.vz == pytest.approx(-G * tau * (1.0 - math.exp(-t / tau)), rel=1e-8)
    assert b.pz == pytest.approx(-G * tau * (t - tau * (1.0 - math.exp(-t / tau))), rel=1e-8)


def test_constant_torque_spins_up_about_one_axis() -> None:
    b = body()
    torque = 0.01
    for _ in range(500):
        b.step(0.001, (0.0, torque, 0.0, 0.0), ZERO4, 1.0, 1.0, NO_FORCE)
    t = 0.5
    alpha = torque / INERTIA[0]
    angle = 0.5 * alpha * t * t
    assert b.wx == pytest.approx(alpha * t, rel=1e-12)
    assert b.qw == pytest.approx(math.cos(angle / 2), abs=1e-9)
    assert b.qx == pytest.approx(math.sin(angle / 2), abs=1e-9)
    assert abs(b.qy) < 1e-12 and abs(b.qz) < 1e-12


def test_torque_free_rotation_conserves_angular_momentum_and_energy() -> None:
    b = body()
    b.wx, b.wy, b.wz = 3.0, -1.0, 2.0
    ix, iy, iz = INERTIA

    def momentum_world() -> tuple[float, ...]:
        lb = (ix * b.wx, iy * b.wy, iz * b.wz)
        qc = (b.qw, -b.qx, -b.qy, -b.qz)  # world_to_body of the conjugate = body_to_world
        return world_to_body(qc, lb)

    l0 = momentum_world()
    e0 = ix * b.wx**2 + iy * b.wy**2 + iz * b.wz**2
    for _ in range(2000):
        b.step(0.001, ZERO4, ZERO4, 1.0, 1.0, NO_FORCE)
    assert momentum_world() == pytest.approx(l0, abs=1e-9)
    assert ix * b.wx**2 + iy * b.wy**2 + iz * b.wz**2 == pytest.approx(e0, rel=1e-9)
    assert b.qw**2 + b.qx**2 + b.qy**2 + b.qz**2 == pytest.approx(1.0, abs=1e-14)


def test_rejects_bad_mass_and_attitude() -> None:
    with pytest.raises(ValueError):
        RigidBody(0.0, INERTIA, G)
    with pytest.raises(ValueError):
        body().set_attitude(0.0, 0.0, 0.0, 0.0)


# -- rotors -------------------------------------------------------------------------------------


def rotors(**kw: float) -> RotorSet:
    return RotorSet(VehicleSettings(**kw))


def test_mixer_round_trips_through_the_wrench() -> None:
    r = rotors()
    request = (5.0, 0.02, -0.03, 0.01)
    r.mix(*request)
    r.thrust_n[:] = r.command_n
    wrench_a, wrench_b = r.wrench_profile([1.0, 1.0, 1.0, 1.0])
    assert wrench_a == pytest.approx(request, abs=1e-12)
    assert wrench_b == pytest.approx(ZERO4, abs=1e-12)


def test_rotor_positions_and_torque_signs() -> None:
    """Front rotors stronger -> nose up (negative pitch torque about body y, FLU);
    left rotors stronger -> left side up (positive roll torque about body x)."""
    r = rotors()
    r.command_n[:] = [1.0, 1.0, 1.0, 1.0]
    r.thrust_n[:] = r.command_n
    (_, _, ty, _), _ = r.wrench_profile([1.2, 1.0, 1.0, 1.2])  # front-left, front-right
    assert ty < 0.0
    (_, tx, _, _), _ = r.wrench_profile([1.2, 1.2, 1.0, 1.0])  # front-left, rear-left
    assert tx > 0.0
    x, y = r.positions_body_m[0]
    assert x > 0.0 and y > 0.0 and math.hypot(x, y) == pytest.approx(0.12)


def test_motor_lag_follows_exact_exponential() -> None:
    r = rotors(motor_time_constant_s=0.02)
    _, decay = r.decays(0.001)
    r.command_n[:] = [2.0, 2.0, 2.0, 2.0]
    for _ in range(20):
        r.advance_motors(decay)
    assert r.thrust_n[0] == pytest.approx(2.0 * (1.0 - math.exp(-1.0)), rel=1e-12)
    assert rotors(motor_time_constant_s=0.0).decays(0.001) == (0.0, 0.0)


def test_mixer_saturation_keeps_attitude_before_yaw_and_limits() -> None:
    r = rotors()
    t_max = r.max_thrust_n
    r.mix(4.0 * r.hover_thrust_n, 0.05, 0.0, 10.0)  # absurd yaw request
    assert all(0.0 <= c <= t_max + 1e-12 for c in r.command_n)
    r.thrust_n[:] = r.command_n
    (_, tx, ty, tz), _ = r.wrench_profile([1.0] * 4)
    assert tx == pytest.approx(0.05, abs=1e-12) and ty == pytest.approx(0.0, abs=1e-12)
    assert 0.0 < tz < 10.0  # yaw clipped to the headroom left


def test_mixer_gives_up_collective_to_hold_roll_at_full_thrust() -> None:
    r = rotors()
    r.mix(100.0, 0.1, 0.0, 0.0)  # more thrust than the rotors have, plus a roll torque
    assert max(r.command_n) == pytest.approx(r.max_thrust_n)
    r.thrust_n[:] = r.command_n
    (thrust, tx, _, _), _ = r.wrench_profile([1.0] * 4)
    assert tx == pytest.approx(0.1, abs=1e-12)
    assert thrust < 4.0 * r.max_thrust_n
