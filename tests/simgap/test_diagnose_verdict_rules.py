"""What a verdict may name: effects of practical size, a thrust drift counted from when the
flight's map was measured, an altimeter bias seen through the estimator's filter (found on
ArduPilot SITL's own physics, issue 24)."""

from __future__ import annotations

import numpy as np
import pytest

from plugins.effects import EFFECTS
from simgap.candidates import build_library
from simgap.channels import PRACTICAL_GAP, Channel
from simgap.fit import rank_and_decide
from simgap.signals import lag_filter
from simgap.vehicle import VehicleDescription
from simgap.where import locate

DT_S = 0.02
R_M = 0.1
VEHICLE = VehicleDescription.of(mass_kg=0.5, rotor_radius_m=R_M, arm_length_m=0.12)
HOVER_CMD = 0.4


def _steps(levels: list[float], hold_s: float) -> np.ndarray:
    """Heights [m] of holds joined by 1 s ramps."""
    z = np.repeat(levels, round(hold_s / DT_S)).astype(float)
    k = round(1.0 / DT_S)
    return np.convolve(np.pad(z, k // 2, mode="edge"), np.ones(k + 1) / (k + 1), "valid")


def _dynamics(rate_per_s: float, seed: int) -> list[Channel]:
    """Two flights far from the ground whose thrust drifts at ``rate_per_s`` from the log's
    start, with 0.25 m/s^2 bursts at every step (a gap no candidate models) and noise."""
    rng = np.random.default_rng(seed)
    t_max = VEHICLE.airframe.weight_n / HOVER_CMD
    out = []
    for i, levels in enumerate(([2.0, 1.4, 1.8, 1.2], [1.3, 1.9, 1.5, 2.1])):
        z = _steps(levels, 10.0)
        t = np.arange(len(z)) * DT_S
        vz = np.gradient(z, DT_S)
        cmd = HOVER_CMD * (1.0 + 0.02 * rng.standard_normal(len(t)))
        nominal = t_max * cmd / VEHICLE.airframe.mass_kg
        burst = 0.25 * np.sin(2 * np.pi * 3.0 * t) * (np.abs(vz) > 0.05)
        noise = 0.01 * rng.standard_normal(len(t))
        measured = nominal * (1.0 - rate_per_s * t) + burst + noise
        out.append(
            Channel(
                "dynamics", f"d{seed}-{i}", t, measured, nominal, z, vz,
                inputs={"cmd": cmd, "t_full": t, "cmd_full": cmd},
                constants={"max_thrust_n": t_max, "mass_kg": VEHICLE.airframe.mass_kg,
                           "t0_s": 0.0},
            )
        )  # fmt: skip
    return out


def _decide(train: list[Channel], test: list[Channel], channel: str):  # type: ignore[no-untyped-def]
    lib = build_library(VEHICLE, {channel: train})
    where = {channel: locate([*train, *test], R_M, np.random.default_rng(0))}
    return rank_and_decide(lib, {channel: train}, {channel: test}, where, R_M)


def test_a_drift_below_the_practical_gap_is_not_named_and_one_above_it_is() -> None:
    # 1e-4 /s over 40 s: at most 0.039 m/s^2, below the practical gap of 0.05
    small = _decide(_dynamics(1e-4, 1), _dynamics(1e-4, 2), "dynamics")
    drift = next(r for r in small.ranking if r.fit.family == "thrust_scale_drift")
    assert PRACTICAL_GAP["dynamics"] == 0.05
    # it fits, closes part of the gap, and the many samples make it "significant"...
    assert drift.delta_ic < -6.0 and drift.fit.closure_test > 0.1
    # ...but it is not named, and the report says why
    assert small.verdict.family == "none", small.verdict
    assert any("below the practical gap" in why for why in small.verdict.reasons)
    # 1e-3 /s: up to 0.39 m/s^2
    large = _decide(_dynamics(1e-3, 1), _dynamics(1e-3, 2), "dynamics")
    assert large.verdict.family == "thrust_scale_drift", large.verdict
    assert large.verdict.combination[0].params["rate_per_s"] == pytest.approx(1e-3, rel=0.2)


def test_a_drift_is_relative_to_the_thrust_when_the_flights_map_was_measured() -> None:
    (ch, _) = _dynamics(0.0, 3)
    lib = build_library(VEHICLE, {"dynamics": [ch]})
    drift = next(c for c in lib.for_channel("dynamics") if c.effect == "thrust_drift")
    none = next(c for c in lib.for_channel("dynamics") if c.family == "none")
    at = 20.0
    measured_at = Channel(
        ch.name, ch.log, ch.t, ch.measured, ch.nominal, ch.height_m, ch.vz_m_s,
        inputs=ch.inputs, constants={**ch.constants, "map_t_s": at},
    )  # fmt: skip
    p = {"thrust_scale": 1.0, "rate_per_s": 1e-3}
    with_drift = drift.predict(measured_at, p)
    flat = none.predict(measured_at, {"thrust_scale": 1.0})
    k = int(np.argmin(np.abs(ch.t - at)))
    assert with_drift[k] == pytest.approx(flat[k], rel=1e-9)  # the map's level at its time
    assert np.all(with_drift[ch.t > at + 1] < flat[ch.t > at + 1])  # less thrust later
    assert np.all(with_drift[ch.t < at - 1] > flat[ch.t < at - 1])  # more before
    # counted from the log's start instead, the same drift is below the map everywhere
    from_start = drift.predict(ch, p)
    assert np.all(from_start[ch.t > 1] < none.predict(ch, {"thrust_scale": 1.0})[ch.t > 1])


def _altimeter(tau_s: float, seed: int) -> list[Channel]:
    """Altimeter channels whose error is a GE bias of the height passed through an
    estimator's first-order lag of ``tau_s``, plus noise."""
    rng = np.random.default_rng(seed)
    out = []
    for i, levels in enumerate(([0.9, 0.3, 0.6, 0.22], [0.25, 0.8, 0.35, 1.2])):
        z = _steps(levels, 8.0)
        t = np.arange(len(z)) * DT_S
        bias = 0.12 * np.exp(-z / (0.8 * 4 * R_M))  # reads high near the ground
        lagged = lag_filter(bias, -np.expm1(-DT_S / tau_s))
        ones = np.ones_like(z)
        out.append(
            Channel(
                "altimeter", f"a{seed}-{i}", t, z + lagged + 0.003 * rng.standard_normal(len(t)),
                z, z, np.gradient(z, DT_S),
                inputs={"t_full": t, "ref_full": z, "thrust_over_weight": ones, "wash_full": ones},
            )
        )  # fmt: skip
    return out


def test_an_altimeter_bias_through_the_estimators_lag_is_found_with_its_time_constant() -> None:
    d = _decide(_altimeter(3.0, 1), _altimeter(3.0, 2), "altimeter")
    assert d.verdict.family == "altimeter_ground_effect", d.verdict
    fit = d.verdict.combination[0]
    assert fit.closure_test >= 0.8
    assert fit.params["estimator_tau_s"] == pytest.approx(3.0, rel=0.3)


def _slewed(rate_per_s: float | None, seed: int) -> list[Channel]:
    """Dynamics flights whose command steps by 0.15 at each height change, the thrust
    slew-limited at ``rate_per_s`` hover thrusts per second (None: not limited)."""
    rng = np.random.default_rng(seed)
    t_max = VEHICLE.airframe.weight_n / HOVER_CMD
    per_rotor = t_max / VEHICLE.airframe.n_rotors
    hover_n = VEHICLE.airframe.weight_n / VEHICLE.airframe.n_rotors
    out = []
    for i in range(2):
        t = np.arange(round(40.0 / DT_S)) * DT_S
        z = np.full(len(t), 1.5)
        steps = np.sign(np.sin(2 * np.pi * t / (4.0 + i)))  # +-1 every 2-2.5 s
        cmd = HOVER_CMD + 0.075 * steps + 0.005 * rng.standard_normal(len(t))
        thrust_cmd = cmd
        if rate_per_s is not None:
            geometry = VEHICLE.airframe.geometry
            slew = EFFECTS.create(
                "motor_slew", geometry=geometry, hover_thrust_n=hover_n, rate_per_s=rate_per_s
            )
            thrust_cmd = slew.limit(cmd * per_rotor, DT_S) / per_rotor
        nominal = t_max * cmd / VEHICLE.airframe.mass_kg
        noise = 0.05 * rng.standard_normal(len(t))
        measured = t_max * thrust_cmd / VEHICLE.airframe.mass_kg + noise
        out.append(
            Channel(
                "dynamics", f"s{seed}-{i}", t, measured, nominal, z, np.zeros_like(z),
                inputs={"cmd": cmd, "t_full": t, "cmd_full": cmd},
                constants={"max_thrust_n": t_max, "mass_kg": VEHICLE.airframe.mass_kg,
                           "t0_s": 0.0},
            )
        )  # fmt: skip
    return out


def test_a_slew_limit_is_named_as_actuator_lag_by_its_rate() -> None:
    d = _decide(_slewed(1.0, 1), _slewed(1.0, 2), "dynamics")
    assert d.verdict.family == "actuator_lag" and d.verdict.effect == "motor_slew", d.verdict
    assert d.verdict.combination[0].params["rate_per_s"] == pytest.approx(1.0, rel=0.2)
    assert d.verdict.closure_test >= 0.8
    clean = _decide(_slewed(None, 1), _slewed(None, 2), "dynamics")
    assert clean.verdict.family == "none"
