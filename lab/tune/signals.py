"""Stochastic test signals (thesis 4.2.6, eqs. 4.31-4.32): a seeded Gaussian generator followed
by a hold of period h, fed to a first-order W1(s) = a0 / (s + a0) or a second-order
W2(s) = wn^2 / (s^2 + 2 xi wn s + wn^2) shaping filter, sampled every simulation step dt.

The filter is integrated exactly over each step (zero-order-hold discretisation: the held input
is constant within a step). For h << 1/bandwidth the held sequence is white noise of two-sided
spectral density sigma_RN^2 h, so the stationary output variance is a0 sigma_RN^2 h / 2 (W1,
as eq. 4.32) and wn sigma_RN^2 h / (4 xi) (W2; the thesis prints 2 xi, which is a factor 2
off: the integral of |W2(jw)|^2 dw / 2 pi is wn / (4 xi)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.linalg import expm, solve_discrete_lyapunov


@dataclass(frozen=True, slots=True)
class ShapedNoise:
    """One test signal: ``order`` 1 (cut-off ``a0_rad_s``) or 2 (``wn_rad_s``, damping ``xi``;
    flat, xi = 1/sqrt(2), by default), generator variance ``variance`` (sigma_RN^2, in the
    signal's unit squared) and hold period ``hold_s`` (None: the simulation step)."""

    order: Literal[1, 2]
    cutoff_rad_s: float
    variance: float
    xi: float = 1.0 / math.sqrt(2.0)
    hold_s: float | None = None

    def __post_init__(self) -> None:
        if self.order not in (1, 2):
            raise ValueError(f"shaping filter order must be 1 or 2, got {self.order}")
        if not self.cutoff_rad_s > 0.0 or not self.variance >= 0.0 or not self.xi > 0.0:
            raise ValueError("need cutoff_rad_s > 0, variance >= 0, xi > 0")
        if self.hold_s is not None and not self.hold_s > 0.0:
            raise ValueError("hold_s must be > 0")

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C) of the filter in controllable form."""
        w = self.cutoff_rad_s
        if self.order == 1:
            return np.array([[-w]]), np.array([w]), np.array([1.0])
        a = np.array([[0.0, 1.0], [-(w**2), -2.0 * self.xi * w]])
        return a, np.array([0.0, w**2]), np.array([1.0, 0.0])

    def theory_variance(self, hold_s: float) -> float:
        """Stationary output variance for white input of density variance * hold_s."""
        density = self.variance * hold_s
        if self.order == 1:
            return self.cutoff_rad_s * density / 2.0
        return self.cutoff_rad_s * density / (4.0 * self.xi)

    def discrete(self, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Ad, Bd, C): exact zero-order-hold discretisation over ``dt_s``."""
        a, b, c = self.state_space()
        n = a.shape[0]
        m = np.zeros((n + 1, n + 1))
        m[:n, :n], m[:n, n] = a * dt_s, b * dt_s
        e = expm(m)
        return e[:n, :n], e[:n, n], c

    def exact_variance(self, dt_s: float) -> float:
        """Stationary variance of the sampled output when the hold equals the step ``dt_s``."""
        ad, bd, c = self.discrete(dt_s)
        p = solve_discrete_lyapunov(ad, self.variance * np.outer(bd, bd))
        return float(c @ p @ c)

    def sample(self, rng: np.random.Generator, n_steps: int, dt_s: float) -> np.ndarray:
        """``n_steps`` samples, one per step of ``dt_s``, starting from rest (value held over
        [t_i, t_i + dt)). The generator draws a new number every ``hold_s`` (>= dt, a multiple
        of it)."""
        hold = dt_s if self.hold_s is None else self.hold_s
        per = round(hold / dt_s)
        if per < 1 or abs(per * dt_s - hold) > 1e-9 * max(1.0, hold):
            raise ValueError(f"hold_s {hold} must be a positive multiple of dt {dt_s}")
        draws = rng.normal(0.0, math.sqrt(self.variance), -(-n_steps // per))
        u = np.repeat(draws, per)[:n_steps]
        ad, bd, c = self.discrete(dt_s)
        x = np.zeros(ad.shape[0])
        out = np.empty(n_steps)
        for i in range(n_steps):
            out[i] = c @ x
            x = ad @ x + bd * u[i]
        return out
