"""Random altimeter faults identified by their statistics, and several effects on one channel
found by forward selection (no simulator: the channels are built from the plugins themselves)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from simgap.candidates import build_library
from simgap.channels import Channel
from simgap.fit import _Model, rank_and_decide
from simgap.stochastic import identify, simulate_residual
from simgap.vehicle import VehicleDescription
from simgap.where import locate

R_M = 0.0762
DT_S = 0.02
TRUE = {"rate_hz": 0.3, "magnitude_m": 0.2}
"""The plugin's zone/full (4 and 1 times 4r) and durations (2-5 s) stay at their defaults."""


def _altimeter(name: str, heights_m: list[float], hold_s: float, fault, seed: int) -> Channel:  # type: ignore[no-untyped-def]
    """An altimeter channel holding at each height: residual = fault (or none) + 3 mm noise."""
    z = np.repeat(heights_m, round(hold_s / DT_S)).astype(float)
    t = np.arange(len(z)) * DT_S
    ch = Channel("altimeter", name, t, z, z, z, np.zeros_like(z))
    measured = z + simulate_residual(ch, fault, 0.003, seed, R_M)
    return Channel("altimeter", name, t, measured, z, z, np.zeros_like(z))


def _flights(fault, seed: int) -> list[Channel]:  # type: ignore[no-untyped-def]
    heights = [[1.5, 0.6, 0.3, 0.45], [0.35, 1.2, 0.5, 0.25], [0.9, 0.4, 0.3, 1.5]]
    return [_altimeter(f"f{i}", h, 30.0, fault, seed + i) for i, h in enumerate(heights)]


@pytest.mark.parametrize("seed", [1, 2])
def test_the_fault_process_is_fitted_and_closes_the_distribution(seed: int) -> None:
    train, test = _flights(TRUE, 10 * seed), _flights(TRUE, 10 * seed + 5)
    fit = identify(train, test, [c.residual for c in train], [c.residual for c in test], R_M)
    assert fit is not None and fit.recognised
    assert fit.episodes_train >= 10
    assert 0.15 <= fit.params["rate_hz"] <= 0.6
    assert 0.1 <= fit.params["magnitude_m"] <= 0.35
    assert fit.params["zone_z_over_r"] <= 6.0  # episodes stop well above the ground
    assert fit.w_after_m < 0.7 * fit.w_before_m
    # the bands far from the ground (z/r >= 16, i.e. z/4r >= 4) hold no fault, before or after
    far = [b for b in fit.bands if b.lo >= 16.0]
    assert far and all(b.onsets == 0 for b in far)
    near = [b for b in fit.bands if b.hi <= 8.0 and b.exposure_s > 10.0]
    assert near and all(b.w_after_m < b.w_before_m for b in near)


def test_noise_alone_holds_no_episodes() -> None:
    train, test = _flights(None, 3), _flights(None, 8)
    assert (
        identify(train, test, [c.residual for c in train], [c.residual for c in test], R_M) is None
    )


def _dynamics(vehicle: VehicleDescription, truth: dict[str, float], seed: int) -> list[Channel]:
    """Dynamics channels of step-descent flights whose measured specific force is the thesis
    GE model times a lagged command (both plugins), plus noise."""
    rng = np.random.default_rng(seed)
    out = []
    for i, levels in enumerate(([1.0, 0.5, 0.25, 0.15], [0.2, 0.6, 0.3, 1.0])):
        z = np.repeat(levels, 400).astype(float)
        z = np.convolve(np.pad(z, 50, mode="edge"), np.ones(101) / 101, "valid")
        t = np.arange(len(z)) * DT_S
        cmd = 0.4 + 0.05 * np.sin(2 * np.pi * 1.3 * t) + 0.02 * rng.standard_normal(len(t))
        ch = Channel(
            "dynamics", f"d{i}", t, np.zeros_like(z), np.zeros_like(z), z, np.gradient(z, DT_S),
            inputs={"cmd": cmd, "t_full": t, "cmd_full": cmd},
            constants={
                "max_thrust_n": vehicle.airframe.weight_n / 0.4,
                "mass_kg": vehicle.airframe.mass_kg,
            },
        )  # fmt: skip
        lib = build_library(vehicle, {"dynamics": [ch]})
        ge = next(c for c in lib.for_channel("dynamics") if c.effect == "thesis")
        lag = next(c for c in lib.for_channel("dynamics") if c.effect == "actuator_lag")
        none = next(c for c in lib.for_channel("dynamics") if c.family == "none")
        p = {"thrust_scale": 1.0, "radius_scale": truth["radius_scale"]}
        p["actuator_lag.tau_s"] = truth["tau_s"]
        measured = _Model.of([ge, lag], none).predict(ch, p) + 0.02 * rng.standard_normal(len(t))
        nominal = none.predict(ch, {"thrust_scale": 1.0})
        out.append(Channel("dynamics", ch.log, t, measured, nominal, z, ch.vz_m_s,
                           inputs=ch.inputs, constants=ch.constants))  # fmt: skip
    return out


def _lag_and_ground_effect() -> tuple[list[Channel], list[Channel], dict[str, Any], Any]:
    """Train and test dynamics flights of a 0.5 kg vehicle with a 0.06 s actuator lag and ground
    effect (radius scale 4), where their residual is significant, and the ranked decision."""
    vehicle = VehicleDescription.of(mass_kg=0.5, rotor_radius_m=R_M, arm_length_m=0.12)
    truth = {"radius_scale": 4.0, "tau_s": 0.06}
    train, test = _dynamics(vehicle, truth, 1), _dynamics(vehicle, truth, 2)
    lib = build_library(vehicle, {"dynamics": train})
    where = {"dynamics": locate([*train, *test], R_M, np.random.default_rng(0))}
    d = rank_and_decide(lib, {"dynamics": train}, {"dynamics": test}, where, R_M)
    return train, test, where, d


def test_forward_selection_names_both_effects_with_their_shares() -> None:
    *_, d = _lag_and_ground_effect()
    fit = d.verdict.combination[0]
    families = {m.family for m in fit.members}
    assert families == {"ground_effect_thrust", "actuator_lag"}, fit.effect
    assert len(fit.shares) == 2 and all(s > 0.05 for s in fit.shares)
    assert sum(fit.shares) == pytest.approx(fit.closure_test)
    assert fit.closure_test >= 0.8


def test_faults_at_the_same_flight_times_are_flagged_as_scheduled() -> None:
    """Episodes at 5, 15 and 25 s of every flight (the scheduled plugin's windows)."""

    def scheduled(name: str, seed: int) -> Channel:
        ch = _altimeter(name, [0.3, 0.5, 0.3, 0.4], 9.0, None, seed)
        bump = sum(0.08 * ((ch.t >= a) & (ch.t < a + 2.0)) for a in (5.0, 15.0, 25.0))
        return Channel("altimeter", name, ch.t, ch.measured + bump, ch.nominal, ch.height_m,
                       ch.vz_m_s)  # fmt: skip

    train = [scheduled(f"a{i}", i) for i in range(2)]
    test = [scheduled(f"b{i}", 10 + i) for i in range(2)]
    fit = identify(train, test, [c.residual for c in train], [c.residual for c in test], R_M)
    assert fit is not None and fit.episodes_train >= 6
    assert fit.time_scheduled and not fit.recognised


def test_random_faults_on_flights_of_one_plan_are_not_taken_for_scheduled() -> None:
    """Every flight steps through the same heights at the same times, so height-driven random
    onsets bunch in flight time; judged against the fitted process on those same heights, they
    are still random."""
    plan = [1.5, 0.3, 1.2, 0.35, 0.9, 0.25]
    train = [_altimeter(f"a{i}", plan, 15.0, TRUE, 40 + i) for i in range(3)]
    test = [_altimeter(f"b{i}", plan, 15.0, TRUE, 50 + i) for i in range(3)]
    fit = identify(train, test, [c.residual for c in train], [c.residual for c in test], R_M)
    assert fit is not None and fit.episodes_train >= 6
    assert not fit.time_scheduled, fit.schedule_p_value
    assert fit.recognised


def test_a_delay_picked_first_is_swapped_for_the_lag_once_ground_effect_is_in() -> None:
    """Started from the latency fit (a delay mimics a short lag when ground effect is left
    out), forward selection adds ground effect and the swap step replaces the delay by the
    lag, judged by cross-validation on the train flights only."""
    from simgap.fit import far_cut_m, forward_select

    train, test, where, d = _lag_and_ground_effect()
    delay = next(r.fit for r in d.ranking if r.fit.family == "latency")
    none = d.none_candidates["dynamics"]
    tau = where["dynamics"].tau_samples
    fit = forward_select(delay, d.ranking, none, train, test, tau, far_cut_m(train, R_M))
    assert {m.family for m in fit.members} == {"ground_effect_thrust", "actuator_lag"}, fit.effect
    assert fit.closure_test >= 0.8


SHORT_FAULT = {"rate_hz": 1.2, "magnitude_m": 0.25, "zone_z_over_r": 1.0, "full_z_over_r": 0.5,
               "min_duration_s": 0.5, "max_duration_s": 1.2}  # fmt: skip


def _short_flights(fault, seed: int) -> list[Channel]:  # type: ignore[no-untyped-def]
    """Two flights of five 6 s holds: a handful of episodes, as on rotorpy's flights."""
    heights = [[1.2, 0.6, 0.3, 0.2, 0.9], [0.25, 1.0, 0.35, 0.8, 1.6]]
    return [_altimeter(f"s{i}", h, 6.0, fault, seed + i) for i, h in enumerate(heights)]


def _identify_short(fault, seed: int):  # type: ignore[no-untyped-def]
    train, test = _short_flights(fault, 10 * seed), _short_flights(fault, 10 * seed + 5)
    return identify(train, test, [c.residual for c in train], [c.residual for c in test], R_M)


def test_on_flights_too_short_for_the_distribution_the_onsets_height_law_recognises_it() -> None:
    fit = _identify_short(SHORT_FAULT, 6)
    assert fit is not None and fit.episodes_train >= 3
    # no random model can close the distribution on these flights, and this one does not...
    assert fit.too_short_for_distribution and fit.closure < 0.1
    # ...but the episodes start near the ground, on train and out of sample on test
    assert fit.height_dependent and fit.test_lr >= 6.0
    assert fit.recognised


def test_episodes_that_do_not_grow_near_the_ground_do_not_predict_the_test_heights() -> None:
    everywhere = {**SHORT_FAULT, "zone_z_over_r": 10.0, "full_z_over_r": 4.0}
    for seed in (1, 2, 6):
        fit = _identify_short(everywhere, seed)
        assert fit is not None and not fit.predicts_heights, seed
