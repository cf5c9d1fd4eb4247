"""The diagnoser on real flights (skipped without the data), and the parts that make it right
there: the paired test, the thrust curve candidate, rest found from the truth."""

from __future__ import annotations

import numpy as np
import pytest

from lab.diagnose.real_flights import SETS, judge, logs_dir, run_set
from simgap.channels import Channel, resting_mask
from simgap.evidence import paired_test
from simgap.logs import FlightLog
from simgap.pipeline import diagnose
from simgap.vehicle import VehicleDescription

G = 9.80665
VEHICLE = VehicleDescription.of(mass_kg=1.5, rotor_radius_m=0.12, arm_length_m=0.35, n_rotors=4)


@pytest.mark.skipif(logs_dir() is None, reason="set GEBRIDGE_OFFBOARD_LOGS to the offboard logs")
def test_real_quad_low_high_cheeseman_meet_their_written_truths() -> None:
    root = logs_dir()
    assert root is not None
    results = [run_set(root, s) for s in SETS]
    verdicts = {name: (ok, what) for name, ok, what in judge(results)}
    assert all(ok for ok, _ in verdicts.values()), verdicts
    for r in results:
        v = r.verdict
        # a named verdict closes part of the gap on its test flights; "none" names the best
        assert (v.family != "none" and v.closure_test > 0.0) or v.reasons
        weights: dict[str, float] = {}
        for x in r.report.diagnosis.ranking:
            weights[x.fit.family] = weights.get(x.fit.family, 0.0) + x.weight
        top = max((f for f in weights if f != "none"), key=weights.__getitem__)
        assert v.family == top or v.reasons  # never against the ranking without a reason


def _channel(name: str, t: np.ndarray, residual: np.ndarray) -> Channel:
    z = np.zeros_like(t)
    return Channel("dynamics", name, t, residual, z, z + 1.0, z)


def test_paired_test_sees_a_consistent_improvement_and_not_a_tie() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 30.0, 0.02)
    chs, worse, better = [], [], []
    for i in range(3):
        noise = np.convolve(rng.normal(0, 0.2, len(t)), np.ones(25) / 25, "same")
        gap = 0.5 * (t > 15.0)
        chs.append(_channel(f"f{i}", t, noise + gap))
        worse.append(noise + gap)
        better.append(noise + 0.1 * gap)
    res = paired_test(chs, worse, better, 0.25)
    assert res.b_better and not res.a_better
    tie = paired_test(chs, worse, worse, 0.25)
    assert not tie.b_better and not tie.a_better


def _log(name: str, t: np.ndarray, z: np.ndarray, cmd: np.ndarray) -> FlightLog:
    vz = np.gradient(z, t)
    return FlightLog(name, {"t": t, "truth_z": z, "truth_vz": vz, "thrust_cmd": cmd})


def _command_for(z: np.ndarray, t: np.ndarray, t_max: float, curvature: float) -> np.ndarray:
    """The command that gives the trajectory's acceleration with a curved thrust map."""
    acc = np.gradient(np.gradient(z, t), t)
    thrust = VEHICLE.airframe.mass_kg * (acc + G)
    u_h = VEHICLE.airframe.mass_kg * G / t_max
    # T = t_max u (1 + f (u / u_h - 1)): solve the quadratic for u
    a, b = t_max * curvature / u_h, t_max * (1.0 - curvature)
    return (-b + np.sqrt(b * b + 4.0 * a * thrust)) / (2.0 * a)


def test_a_square_law_thrust_map_is_named_as_the_thrust_curve_not_an_effect() -> None:
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 40.0, 0.01)
    logs = []
    for i in range(4):
        f = 0.2 + 0.05 * i
        z = 2.0 + 0.5 * np.sin(2 * np.pi * f * t)
        cmd = _command_for(z, t, 32.0, curvature=1.0)
        z_seen = z + rng.normal(0.0, 1e-4, len(t))  # motion capture noise
        logs.append(_log(f"flight{i}", t, z_seen, np.clip(cmd, 0.05, 0.95)))
    report = diagnose(logs[:2], logs[2:], VEHICLE)
    v = report.diagnosis.verdict
    assert v.family == "thrust_curve", (v.family, v.reasons)
    assert v.closure_test > 0.5
    assert v.combination[0].params["curvature"] > 0.7


def test_rest_on_the_gear_with_hover_thrust_is_found_from_the_truth() -> None:
    rng = np.random.default_rng(2)
    t = np.arange(0.0, 20.0, 0.02)
    z = np.where(t < 10.0, 1.0, np.maximum(1.0 - 0.5 * (t - 10.0), 0.04))
    z = z + np.where(z > 0.05, 0.004 * np.sin(2 * np.pi * 0.7 * t), 0.0)
    z = z + rng.normal(0.0, 1e-4, len(t))
    vz = np.gradient(z, t)
    cmd = np.full(len(t), 0.45)  # near hover after touchdown: the command does not tell
    rest = resting_mask(z, vz, cmd, 25)
    assert rest[t > 13.5].mean() > 0.8 and not rest[t < 11.5].any()
    assert abs(float(np.median(z[rest])) - 0.04) < 0.002


def test_hovering_close_to_the_floor_is_not_rest() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 30.0, 0.02)
    # a hover held near the floor keeps moving by the controller's corrections
    wander = np.convolve(rng.normal(0, 0.004, len(t)), np.ones(15) / 15 * 4, "same")
    z = np.where(t < 10.0, 1.0, 0.07) + wander
    vz = np.gradient(z, t)
    rest = resting_mask(z, vz, np.full(len(t), 0.40), 25)
    assert not rest.any()
