"""Outer-loop PD on the vision altitude (thesis eq. 5.22), the base of every other law."""

from __future__ import annotations

import math

from plugins.base import AltitudeMeasurements, Detection, Reference
from plugins.controllers import CONTROLLERS
from plugins.detectors.sampled_rate import SampledRate


def saturate(value: float, limit: float) -> float:
    """``value`` clipped to [-limit, limit]."""
    return max(-limit, min(limit, value))


def check_gain(name: str, value: float, lower: float = 0.0, upper: float = math.inf) -> float:
    """``value`` as float, or a ValueError naming the gain when it is outside [lower, upper]."""
    value = float(value)
    if not lower <= value <= upper:
        raise ValueError(f"{name} must be in [{lower}, {upper}], got {value}")
    return value


class TrackingError:
    """e = z_ref - y_v [m] and e_dot = zdot_ref - d/dt y_v [m/s].

    d/dt y_v is the backward difference over the real interval between two new vision samples
    (``meas.t_v_s``; None means every call brings a new sample at ``meas.t_s``).
    """

    def __init__(self) -> None:
        self._vision_rate = SampledRate()
        self.e_m = 0.0
        self.e_dot_m_s = 0.0

    def reset(self) -> None:
        self._vision_rate.reset()
        self.e_m = 0.0
        self.e_dot_m_s = 0.0

    def update(self, meas: AltitudeMeasurements, ref: Reference) -> tuple[float, float]:
        t_v = meas.t_s if meas.t_v_s is None else meas.t_v_s
        self.e_m = ref.z_m - meas.y_v_m
        self.e_dot_m_s = ref.vz_m_s - self._vision_rate.update(t_v, meas.y_v_m)
        return self.e_m, self.e_dot_m_s


@CONTROLLERS.register("pd")
class PD:
    """Thesis eq. (5.22): v_ref = kp1 (z_ref - y_v) + kd1 d/dt(z_ref - y_v) + zdot_ref [m/s].

    Defaults are the thesis simulation gains (kp1 = 1, kd1 = 0.1). The command is clipped to
    +-max_vz_m_s (a safety limit; the thesis simulation stays below 0.8 m/s).
    """

    def __init__(self, kp1: float = 1.0, kd1: float = 0.1, max_vz_m_s: float = 1.0) -> None:
        self.kp1 = check_gain("kp1", kp1)
        self.kd1 = check_gain("kd1", kd1)
        if not self.kp1 / (1.0 + self.kd1) > 0.0:
            raise ValueError("kp1 / (1 + kd1) must be > 0 (thesis Proposition 1)")
        self.max_vz_m_s = check_gain("max_vz_m_s", max_vz_m_s, lower=1e-9)
        self.error = TrackingError()

    def reset(self) -> None:
        self.error.reset()

    def law(self, meas: AltitudeMeasurements, ref: Reference) -> float:
        """The unsaturated PD command u_p^n [m/s]; updates ``self.error``."""
        e, e_dot = self.error.update(meas, ref)
        return self.kp1 * e + self.kd1 * e_dot + ref.vz_m_s

    def update(self, meas: AltitudeMeasurements, ref: Reference, detection: Detection) -> float:
        return saturate(self.law(meas, ref), self.max_vz_m_s)
