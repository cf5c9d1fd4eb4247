"""Flights too short for a random model to close the altimeter gap in distribution: the fault
process is recognised from its height dependence and its consistency with the real residual."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from simgap.channels import Channel
from simgap.stochastic import LR_ALPHA, StochasticFit, identify, simulate_residual

R_M = 0.0762
DT_S = 0.02


def _fit() -> StochasticFit:
    def flight(name: str, heights: list[float], seed: int) -> Channel:
        z = np.repeat(heights, round(30.0 / DT_S)).astype(float)
        t = np.arange(len(z)) * DT_S
        ch = Channel("altimeter", name, t, z, z, z, np.zeros_like(z))
        fault = {"rate_hz": 0.3, "magnitude_m": 0.2}
        return Channel("altimeter", name, t, z + simulate_residual(ch, fault, 0.003, seed, R_M),
                       z, z, np.zeros_like(z))  # fmt: skip

    train = [flight("a", [1.5, 0.3, 0.45], 1), flight("b", [0.35, 1.2, 0.25], 2)]
    test = [flight("c", [0.9, 0.3, 1.5], 3), flight("d", [0.4, 0.3, 1.5], 4)]
    fit = identify(train, test, [c.residual for c in train], [c.residual for c in test], R_M)
    assert fit is not None
    return fit


def test_too_short_to_close_needs_height_dependence_and_consistency() -> None:
    fit = _fit()
    # the process's own draws spread wider than real differs from noise: no closure possible
    short = replace(fit, w_before_m=0.010, w_after_m=0.013, w_floor_m=0.014, w_null_limit_m=0.02)
    assert short.too_short_to_close and short.closure < 0
    assert replace(short, lr_p_value=LR_ALPHA / 10).recognised
    # episodes that do not grow near the ground are not this fault
    assert not replace(short, lr_p_value=0.5).recognised
    # a real residual outside the process's own spread is not it either
    assert not replace(short, lr_p_value=LR_ALPHA / 10, w_null_limit_m=0.012).recognised
    # long enough flights are judged by their closure in distribution alone
    long = replace(short, w_floor_m=0.005, lr_p_value=LR_ALPHA / 10)
    assert not long.too_short_to_close and not long.recognised
