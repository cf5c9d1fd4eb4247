"""Stochastic test signals (4.31)-(4.32): seeded, held, and with the spectral variance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lab.tune.signals import ShapedNoise


@pytest.mark.parametrize(
    "noise", [ShapedNoise(1, 1.0, 0.1), ShapedNoise(2, 0.5, 3.0), ShapedNoise(2, 5.5, 5.0)]
)
def test_long_signal_has_the_filter_variance(noise):
    dt = 0.01
    x = noise.sample(np.random.default_rng(0), 400_000, dt)
    measured = float(np.var(x[20_000:]))
    assert measured == pytest.approx(noise.exact_variance(dt), rel=0.08)
    # the white-noise (4.32) value is the small-step limit of the exact one
    assert noise.exact_variance(1e-4) == pytest.approx(noise.theory_variance(1e-4), rel=0.01)


def test_second_order_variance_is_wn_over_4_xi():
    n = ShapedNoise(2, 2.0, 1.0, xi=1 / math.sqrt(2))
    assert n.theory_variance(0.01) == pytest.approx(2.0 * 0.01 / (4 / math.sqrt(2)))


def test_same_seed_same_signal_and_the_hold_repeats_draws():
    n = ShapedNoise(1, 50.0, 1.0, hold_s=0.05)
    a = n.sample(np.random.default_rng(7), 500, 0.01)
    assert np.array_equal(a, n.sample(np.random.default_rng(7), 500, 0.01))
    assert not np.array_equal(a, n.sample(np.random.default_rng(8), 500, 0.01))
    flat = ShapedNoise(1, 1e6, 1.0, hold_s=0.05).sample(np.random.default_rng(7), 500, 0.01)
    steps = np.flatnonzero(np.abs(np.diff(flat)) > 1e-9) + 1
    assert set(steps % 5) <= {0, 1}  # a fast filter follows the input, which changes every 5 steps


def test_bad_filters_are_rejected():
    with pytest.raises(ValueError, match="order"):
        ShapedNoise(3, 1.0, 1.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="cutoff"):
        ShapedNoise(1, 0.0, 1.0)
    with pytest.raises(ValueError, match="multiple"):
        ShapedNoise(1, 1.0, 1.0, hold_s=0.015).sample(np.random.default_rng(0), 10, 0.01)
