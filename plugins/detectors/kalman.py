"""Kalman-filter altimeter fault detector: estimates the bias delta and its rate (filterpy)."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.stats import chi2

from plugins.base import AltitudeMeasurements, Detection
from plugins.detectors import DETECTORS
from plugins.detectors.residual import Residual

RateSource = Literal["filter", "residual"]
RATE_SOURCES: tuple[RateSource, ...] = ("filter", "residual")

_H_INERTIAL = np.array([[0.0, 1.0, 0.0, 0.0]])  # y_i = zdot


def altimeter_row(age_s: float) -> np.ndarray:
    """H of y_r sampled ``age_s`` before the filter time: z + delta back-propagated along the
    constant-rate model, y_r = (z - age zdot) + (delta - age deltadot)."""
    return np.array([[1.0, -age_s, 1.0, -age_s]])


def vision_row(age_s: float) -> np.ndarray:
    """H of y_v sampled ``age_s`` before the filter time: y_v = z - age zdot."""
    return np.array([[1.0, -age_s, 0.0, 0.0]])


def _white_accel_q(sigma: float, dt: float) -> np.ndarray:
    """Process noise of a (position, rate) pair driven by white acceleration of density sigma^2."""
    q: np.ndarray = sigma * sigma * np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]])
    return q


@DETECTORS.register("kalman")
class KalmanDetector:
    """State [z, zdot, delta, deltadot] at the outer-loop time t from y_r = z + delta,
    y_v = z, y_i = zdot (eq. 5.17).

    z and delta are each a constant-rate model driven by white acceleration (densities
    ``accel_noise`` and ``bias_accel_noise``); with a finite ``rate_time_constant_s`` tau the
    bias rate decays as exp(-dt / tau) between updates (the GE faults are ramps of 0.2-1.5 s,
    not lasting drifts), so a fast fault end is not extrapolated into an overshoot.

    Each measurement is applied only when it is new (``t_r_s`` / ``t_v_s``) and at its own
    sample time: a y_r held for up to 0.2 s or a late vision sample is compared with the
    state propagated back to when it was taken (``altimeter_row`` / ``vision_row``), so a
    descent does not look like a fault. Predictions use the real time step.

    Fault (two conditions): the bias is significant, [delta, deltadot] P_b^-1 [delta,
    deltadot]' > chi2_2(1 - alpha) with P_b the filter's covariance of the pair (``alpha`` =
    None: no such gate; P_b swells between the 0.2 s altimeter samples, so near a size
    threshold the gate makes the flag chatter), and, when ``delta_on_m`` > 0, large: the flag
    rises when |delta| > ``delta_on_m`` and falls when |delta| < ``delta_off_m`` (hysteresis;
    default ``delta_off_m`` = ``delta_on_m``).

    Returns delta at t as ``delta_m``; as ``delta_rate_m_s`` (for FTC 1) deltadot estimated at
    the newest altimeter sample and held until the next one (like the thesis's r2, so a
    decaying rate model does not fade the compensation between samples), or with
    ``rate_from`` = "residual" the r2 of eq. (5.18) itself (FTC 1 then adds k_a r2 exactly as
    eq. 5.27 and the filter only decides when); sqrt of the statistic as ``j``; the raw
    residual of eq. (5.18) as ``residual``.
    """

    def __init__(
        self,
        sigma_r_m: float = 0.01,
        sigma_v_m: float = 0.01,
        sigma_i_m_s: float = 0.05,
        accel_noise: float = 2.0,
        bias_accel_noise: float = 2.0,
        alpha: float | None = 1e-3,
        delta_on_m: float = 0.0,
        delta_off_m: float | None = None,
        rate_time_constant_s: float = math.inf,
        rate_from: RateSource = "filter",
    ) -> None:
        for name, value in (
            ("sigma_r_m", sigma_r_m),
            ("sigma_v_m", sigma_v_m),
            ("sigma_i_m_s", sigma_i_m_s),
            ("accel_noise", accel_noise),
            ("bias_accel_noise", bias_accel_noise),
        ):
            if not value > 0.0:
                raise ValueError(f"{name} must be > 0, got {value}")
        if alpha is None and not delta_on_m > 0.0:
            raise ValueError("alpha=None (no significance gate) needs delta_on_m > 0")
        if alpha is not None and not 0.0 < alpha < 1.0:
            raise ValueError(f"alpha must be in (0, 1) or None, got {alpha}")
        off = delta_on_m if delta_off_m is None else delta_off_m
        if not 0.0 <= off <= delta_on_m:
            raise ValueError(
                f"need 0 <= delta_off_m <= delta_on_m, got {delta_off_m} and {delta_on_m}"
            )
        self.delta_on_m, self.delta_off_m = float(delta_on_m), float(off)
        if not rate_time_constant_s > 0.0:
            raise ValueError(f"rate_time_constant_s must be > 0, got {rate_time_constant_s}")
        self.rate_time_constant_s = float(rate_time_constant_s)
        if rate_from not in RATE_SOURCES:
            raise ValueError(f"rate_from must be one of {RATE_SOURCES}, got {rate_from!r}")
        self.rate_from: RateSource = rate_from
        self._r = {"r": sigma_r_m**2, "v": sigma_v_m**2, "i": sigma_i_m_s**2}
        self.accel_noise = float(accel_noise)
        self.bias_accel_noise = float(bias_accel_noise)
        self.gate = -math.inf if alpha is None else float(chi2.ppf(1.0 - alpha, df=2))
        self.residual = Residual()
        self.kf = KalmanFilter(dim_x=4, dim_z=1)
        self.reset()

    def reset(self) -> None:
        self.residual.reset()
        self._t_s: float | None = None
        self._t_r_s = -math.inf
        self._t_v_s = -math.inf
        self._large = False
        self._held_rate_m_s = 0.0

    def _start(self, meas: AltitudeMeasurements) -> None:
        self.kf.x = np.array([[meas.y_v_m], [meas.y_i_m_s], [0.0], [0.0]])
        self.kf.P = np.diag([self._r["v"], self._r["i"], self._r["r"], self._r["i"]])

    def _predict(self, dt: float) -> None:
        f = np.eye(4)
        f[0, 1] = f[2, 3] = dt
        tau = self.rate_time_constant_s
        if math.isfinite(tau):  # deltadot is a first-order Gauss-Markov process
            decay = math.exp(-dt / tau)
            f[2, 3], f[3, 3] = tau * (1.0 - decay), decay
        q = np.zeros((4, 4))
        q[:2, :2] = _white_accel_q(self.accel_noise, dt)
        q[2:, 2:] = _white_accel_q(self.bias_accel_noise, dt)
        self.kf.predict(F=f, Q=q)

    def update(self, meas: AltitudeMeasurements) -> Detection:
        r1, r2 = self.residual.update(meas)
        t_r = meas.t_s if meas.t_r_s is None else meas.t_r_s
        t_v = meas.t_s if meas.t_v_s is None else meas.t_v_s
        if self._t_s is None:
            self._start(meas)
        elif meas.t_s > self._t_s:
            self._predict(meas.t_s - self._t_s)
        self._t_s = meas.t_s
        new_altitude = t_r > self._t_r_s
        if new_altitude:
            self.kf.update(meas.y_r_m, R=self._r["r"], H=altimeter_row(meas.t_s - t_r))
            self._t_r_s = t_r
        if t_v > self._t_v_s:
            self.kf.update(meas.y_v_m, R=self._r["v"], H=vision_row(meas.t_s - t_v))
            self._t_v_s = t_v
        self.kf.update(meas.y_i_m_s, R=self._r["i"], H=_H_INERTIAL)
        bias = self.kf.x[2:, 0]
        if new_altitude:
            self._held_rate_m_s = float(bias[1])
        stat = float(bias @ np.linalg.solve(self.kf.P[2:, 2:], bias))
        size = abs(float(bias[0]))
        self._large = size > (self.delta_off_m if self._large else self.delta_on_m)
        return Detection(
            fault=stat > self.gate and self._large,
            j=math.sqrt(stat),
            residual=(r1, r2),
            delta_m=float(bias[0]),
            delta_rate_m_s=self._held_rate_m_s if self.rate_from == "filter" else r2,
        )
