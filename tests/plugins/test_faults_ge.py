"""Altimeter fault models: stochastic GE episodes, the range jump over a table, none, ge_bias."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plugins.base import AltimeterContext
from plugins.faults import ALTIMETER_FAULTS

BEBOP_R_M = 0.0762  # propeller radius r; the fault models use R = 4 r = 0.3048 m


def ctx(t_s: float, height_m: float, surface_m: float = 0.0) -> AltimeterContext:
    return AltimeterContext(
        t_s=t_s,
        altitude_m=height_m + surface_m,
        height_m=height_m,
        surface_m=surface_m,
        vz_m_s=0.0,
        rotor_radius_m=BEBOP_R_M,
    )


def fly(fault, height_m, seed: int, duration_s: float = 60.0, dt_s: float = 0.05):
    """delta at a constant (or per-sample, if callable) height; returns (t, delta, episodes)."""
    fault.reset(np.random.default_rng(seed))
    t = np.arange(0.0, duration_s + 1e-9, dt_s)
    out = np.empty_like(t)
    episodes = []
    for k, tk in enumerate(t):
        z = height_m(tk) if callable(height_m) else height_m
        out[k] = fault.delta(ctx(float(tk), z))
        ep = getattr(fault, "episode", None)
        if ep is not None and (not episodes or episodes[-1] is not ep):
            episodes.append(ep)
    return t, out, episodes


def stochastic(**params):
    return ALTIMETER_FAULTS.create("stochastic_ge", **params)


def test_stochastic_ge_is_deterministic_given_the_seed():
    _, a, _ = fly(stochastic(), 0.35, seed=7)
    _, b, _ = fly(stochastic(), 0.35, seed=7)
    _, c, _ = fly(stochastic(), 0.35, seed=8)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_stochastic_ge_does_not_depend_on_the_call_rate_at_constant_height():
    _, fast, _ = fly(stochastic(), 0.4, seed=3, dt_s=0.01)
    _, slow, _ = fly(stochastic(), 0.4, seed=3, dt_s=0.04)
    assert np.allclose(fast[::4], slow, atol=1e-9)
    assert np.abs(slow).max() > 0.03  # the comparison covers real episodes


def test_stochastic_ge_episodes_near_the_ground_and_never_far_away():
    near = [fly(stochastic(), 0.3, seed=s, duration_s=120.0)[2] for s in range(8)]
    assert sum(len(e) for e in near) >= 8  # expected ~7 per 120 s at z/R < 1
    for seed in range(8):
        _, far, eps = fly(stochastic(), 1.5, seed=seed, duration_s=120.0)  # z/R = 4.9 > 4
        assert not eps
        assert np.all(far == 0.0)


def test_stochastic_ge_episodes_last_2_to_5_s_with_either_sign():
    episodes = [e for s in range(20) for e in fly(stochastic(), 0.3, seed=s)[2]]
    durations = np.array([e.end_s - e.start_s for e in episodes])
    assert np.all((durations >= 2.0) & (durations <= 5.0))
    signs = {math.copysign(1.0, e.amplitude_m) for e in episodes}
    assert signs == {-1.0, 1.0}


def test_stochastic_ge_magnitude_matches_the_bebop_and_grows_near_the_ground():
    # full proximity (z/R <= 1): episode sizes U(0.2, 1) * 0.25 m = 0.05..0.25 m,
    # plus at most 0.005 * sqrt(2/6) * 6 = 0.017 m of turbulence
    peaks_low = np.array([np.abs(fly(stochastic(), 0.3, seed=s)[1]).max() for s in range(20)])
    peaks_high = np.array([np.abs(fly(stochastic(), 0.8, seed=s)[1]).max() for s in range(20)])
    assert peaks_low.max() <= 0.25 + 0.018
    with_episode = peaks_low[peaks_low > 0.02]
    assert len(with_episode) >= 15 and with_episode.min() >= 0.05 - 0.018
    # z = 0.8 m: proximity (4 - 2.62) / 3 = 0.46 and fewer episodes; measured means over
    # these seeds: 0.204 m at 0.3 m vs 0.070 m at 0.8 m
    assert peaks_low.mean() > 2.0 * peaks_high.mean()


def test_stochastic_ge_grows_while_the_vehicle_descends_and_is_smooth():
    # one episode forced early (high rate); the vehicle descends from 1.1 m to 0.3 m
    fault = stochastic(rate_hz=2.0, turbulence_m=0.0, min_duration_s=5.0, max_duration_s=5.0)
    t, d, eps = fly(fault, lambda t: max(1.1 - 0.4 * t, 0.3), seed=1, duration_s=8.0, dt_s=0.01)
    first = eps[0]
    inside = (t > first.start_s + first.ramp_up_s) & (t < first.end_s - first.ramp_down_s)
    size = np.abs(d[inside])
    assert np.all(np.diff(size) >= -1e-12) and size[-1] > size[0]
    assert np.abs(np.diff(d)).max() < 0.02  # no jumps at 100 Hz: the vehicle can react


def test_stochastic_ge_rejects_misuse():
    fault = stochastic()
    with pytest.raises(RuntimeError, match="reset"):
        fault.delta(ctx(0.0, 0.3))
    fault.reset(np.random.default_rng(0))
    fault.delta(ctx(1.0, 0.3))
    with pytest.raises(ValueError, match="backwards"):
        fault.delta(ctx(0.5, 0.3))
    with pytest.raises(ValueError, match="unknown parameter"):
        stochastic(magnitude=0.1)
    with pytest.raises(ValueError, match="rate_hz"):
        stochastic(rate_hz=-1.0)


def test_range_surface_jump_is_table_height_times_weight():
    jump = ALTIMETER_FAULTS.create("range_surface_jump")
    jump.reset(np.random.default_rng(0))
    assert jump.delta(ctx(0.0, 1.0, surface_m=0.0)) == 0.0
    # thesis 6.3: a 1 m table under a 1.5 m flight, weight 0.9: -0.9 m
    assert jump.delta(ctx(0.01, 0.5, surface_m=1.0)) == pytest.approx(-0.9)
    # a 0.7 m table with weight 0.5: -0.35 m
    half = ALTIMETER_FAULTS.create("range_surface_jump", range_weight=0.5)
    half.reset(np.random.default_rng(0))
    assert half.delta(ctx(0.0, 0.8, surface_m=0.7)) == pytest.approx(-0.35)


def test_range_surface_jump_settles_with_first_order_lag():
    jump = ALTIMETER_FAULTS.create("range_surface_jump", settle_s=0.5)
    jump.reset(np.random.default_rng(0))
    assert jump.delta(ctx(0.0, 1.0)) == 0.0
    for k in range(1, 51):  # 0.5 s over a 0.7 m table at 100 Hz
        d = jump.delta(ctx(k * 0.01, 0.3, surface_m=0.7))
    # one time constant: -0.63 (1 - e^-1) = -0.63 * 0.6321206 = -0.3982360
    assert d == pytest.approx(-0.3982360, rel=1e-6)


@pytest.mark.parametrize("settle_s", [0.0, 0.4])
def test_range_surface_jump_series_equals_the_calls_in_turn(settle_s: float) -> None:
    """delta_series over a table pass (irregular steps) gives what delta gives call by call."""
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.005, 0.03, 400))
    surface = np.where((t > 2.0) & (t < 5.0), 0.45, 0.0)
    one, batch = (ALTIMETER_FAULTS.create("range_surface_jump", settle_s=settle_s) for _ in "ab")
    one.reset(rng)
    batch.reset(rng)
    pairs = zip(t, surface, strict=True)
    calls = [one.delta(ctx(float(ti), 0.8, surface_m=float(s))) for ti, s in pairs]
    half = len(t) // 2  # in two parts: the state carries over
    series = np.concatenate([batch.delta_series(t[:half], surface[:half]),
                             batch.delta_series(t[half:], surface[half:])])  # fmt: skip
    np.testing.assert_allclose(series, calls, rtol=1e-12, atol=1e-12)
    assert min(calls) < -0.3


def test_ge_bias_fault_hand_value():
    bias = ALTIMETER_FAULTS.create("ge_bias")
    bias.reset(np.random.default_rng(0))
    # -0.1 exp(-0.48 / (1 * 4 * 0.0762)) = -0.1 exp(-1.5748031) = -0.1 * 0.2070483
    assert bias.delta(ctx(0.0, 0.48)) == pytest.approx(-0.02070483, rel=1e-6)


@pytest.mark.parametrize("name", ALTIMETER_FAULTS.names())
def test_altimeter_fault_contract(name):
    heights = [1.5, 1.0, 0.6, 0.3, 0.1, 0.0]
    runs = []
    for _ in range(2):
        fault = ALTIMETER_FAULTS.create(name)
        _, d, _ = fly(fault, lambda t: heights[int(t) % len(heights)], seed=5, duration_s=30.0)
        runs.append(d)
    assert np.all(np.isfinite(runs[0]))
    assert np.array_equal(runs[0], runs[1])
    for spec in ALTIMETER_FAULTS[name].parameters.values():
        assert spec.lower <= spec.default <= spec.upper


def test_none_fault_is_zero():
    _, d, _ = fly(ALTIMETER_FAULTS.create("none"), 0.2, seed=0, duration_s=5.0)
    assert np.all(d == 0.0)
