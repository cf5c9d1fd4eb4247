"""Signal helpers on uniformly sampled series: smoothed derivatives, low-pass, held samples."""

from __future__ import annotations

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
    """First-order lag y' = (u - y) / tau of a sampled input, y0 = u0.

    y[n] = y[n-1] + a (m[n] - y[n-1]), a = 1 - exp(-dt/tau), with m[n] = (u[n-1] + u[n]) / 2
    the mean input over the step (exact for a linearly varying input to first order), so the
    discrete lag has no half-step advance.
    """
    if tau_s <= 0.0:
        return np.asarray(u, dtype=np.float64)
    return lag_filter(u, -float(np.expm1(-dt_s / tau_s)))


def lag_filter(u: FloatArray, a: float) -> FloatArray:
    """y[n] = y[n-1] + a (m[n] - y[n-1]) with m[n] the step-mean input (see first_order_lag)."""
    from scipy.signal import lfilter

    u = np.asarray(u, dtype=np.float64)
    m = np.concatenate((u[:1], 0.5 * (u[1:] + u[:-1])))
    y, _ = lfilter([a], [1.0, -(1.0 - a)], m, zi=[(1.0 - a) * u[0]])
    return y


def delayed(t: FloatArray, x: FloatArray, delay_s: float) -> FloatArray:
    """x(t - delay) by linear interpolation (held at the first value before the start)."""
    return np.interp(t - delay_s, t, x)
