"""Signal helpers on uniformly sampled series: smoothed derivatives, low-pass, held samples."""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import uniform_filter1d
from scipy.signal import savgol_filter

from plugins.base import FloatArray


def savgol_derivative(
    x: FloatArray, dt_s: float, deriv: int, window_s: float, polyorder: int = 3
) -> FloatArray:
    """Savitzky-Golay smoothed ``deriv``-th derivative of ``x`` sampled every ``dt_s`` [s].

    The window is ``window_s`` rounded to an odd number of samples (at least polyorder + 2).
    """
    n = max(round(window_s / dt_s) | 1, polyorder + 2 + (polyorder + 1) % 2)
    n = min(n, len(x) - (1 - len(x) % 2))
    if n <= polyorder:
        raise ValueError(f"series of {len(x)} samples is too short for smoothed differentiation")
    return savgol_filter(x, n, polyorder, deriv=deriv, delta=dt_s, mode="interp")


def moving_average(x: FloatArray, window: int) -> FloatArray:
    """Centred moving average over ``window`` samples (edges use the nearest value)."""
    if window <= 1:
        return np.asarray(x, dtype=np.float64)
    return uniform_filter1d(np.asarray(x, dtype=np.float64), size=window, mode="nearest")


def update_mask(x: FloatArray) -> np.ndarray:
    """True where a held (sample-and-hold) signal takes a new value, plus the first sample.

    A sensor published at a low rate and logged at a high one repeats its last value; only
    the samples where it changes carry a new measurement.
    """
    mask = np.ones(len(x), dtype=bool)
    mask[1:] = x[1:] != x[:-1]
    return mask


def is_held(x: FloatArray, min_repeat: float = 0.3) -> bool:
    """True if at least ``min_repeat`` of consecutive samples repeat (a sample-and-hold log)."""
    if len(x) < 3:
        return False
    return float(np.mean(x[1:] == x[:-1])) >= min_repeat


def first_order_lag(u: FloatArray, dt_s: float, tau_s: float) -> FloatArray:
    """First-order lag y' = (u - y) / tau of a sampled input, y0 = u0 (see :func:`lag_filter`)."""
    if tau_s <= 0.0:
        return np.asarray(u, dtype=np.float64)
    return lag_filter(u, -float(np.expm1(-dt_s / tau_s)))


def lag_filter(u: FloatArray, a: float) -> FloatArray:
    """The first-order lag whose one-step gain on a held input is ``a`` (a = 1 - exp(-dt/tau)),
    applied exactly to the sampled input taken as linear between samples (first-order hold):

        y[n] = (1 - a) y[n-1] + (a - b) u[n-1] + b u[n],  b = 1 + a / ln(1 - a)

    (b = 1 at a = 1: no lag). Unlike a held (or step-mean) input, this adds no delay of its own
    at any tau, so a lag much shorter than a sample step stays a lag and is not read as a
    delay; y starts at u[0].
    """
    from scipy.signal import lfilter

    u = np.asarray(u, dtype=np.float64)
    if a >= 1.0:
        return u.copy()
    b = 1.0 + a / math.log1p(-a)
    y, _ = lfilter([b, a - b], [1.0, -(1.0 - a)], u, zi=[(1.0 - b) * u[0]])
    return y


def delayed(t: FloatArray, x: FloatArray, delay_s: float) -> FloatArray:
    """x(t - delay) by linear interpolation (held at the first value before the start)."""
    return np.interp(t - delay_s, t, x)
