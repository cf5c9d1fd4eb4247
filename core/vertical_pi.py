"""The autopilot's vertical velocity PI on the altimeter (thesis eq. 5.23)."""

from __future__ import annotations

import math


class VerticalVelocityPI:
    """u_v = kp (v_ref - d/dt y_r) + ki int(v_ref - d/dt y_r) dt  [m/s^2] (eq. 5.23).

    ``update`` is called once per inner-loop period with the altimeter reading y_r [m]; d/dt y_r
    is the backward difference over that period (0 at the first call), which is how an
    altimeter fault step reaches the vehicle. v_ref is clipped to +-max_vz_m_s; the output to
    [accel_min_m_s2, accel_max_m_s2] (e.g. -g for zero thrust and (T/W - 1) g for full thrust;
    +-inf for the thesis's unbounded double integrator). Anti-windup: the integral is frozen
    while the output is saturated and the error pushes further into saturation.
    """

    def __init__(
        self,
        kp: float = 10.0,
        ki: float = 10.0,
        max_vz_m_s: float = 1.0,
        accel_min_m_s2: float = -math.inf,
        accel_max_m_s2: float = math.inf,
        anti_windup: bool = True,
    ) -> None:
        if not (kp > 0.0 and ki >= 0.0 and max_vz_m_s > 0.0):
            raise ValueError(f"need kp > 0, ki >= 0, max_vz_m_s > 0; got {kp}, {ki}, {max_vz_m_s}")
        if not accel_min_m_s2 < accel_max_m_s2:
            raise ValueError("accel_min_m_s2 must be < accel_max_m_s2")
        self.kp, self.ki, self.max_vz_m_s = float(kp), float(ki), float(max_vz_m_s)
        self.accel_min_m_s2, self.accel_max_m_s2 = float(accel_min_m_s2), float(accel_max_m_s2)
        self.anti_windup = bool(anti_windup)
        self.reset()

    def reset(self, trim_accel_m_s2: float = 0.0) -> None:
        """Forget the last reading; start the integral at ``trim_accel_m_s2`` (output at rest)."""
        self.integral_m_s2 = trim_accel_m_s2
        self.vz_m_s = 0.0
        self._y_prev_m: float | None = None

    def update(self, v_ref_m_s: float, y_r_m: float, dt_s: float) -> float:
        """Commanded vertical acceleration u_v [m/s^2] (gravity excluded, eq. 5.9)."""
        if self._y_prev_m is not None:
            self.vz_m_s = (y_r_m - self._y_prev_m) / dt_s
        self._y_prev_m = y_r_m
        v_ref = max(-self.max_vz_m_s, min(self.max_vz_m_s, v_ref_m_s))
        error = v_ref - self.vz_m_s
        integral = self.integral_m_s2 + self.ki * error * dt_s
        u = self.kp * error + integral
        if not self.anti_windup:
            self.integral_m_s2 = integral
            return min(self.accel_max_m_s2, max(self.accel_min_m_s2, u))
        if u > self.accel_max_m_s2:
            u = self.accel_max_m_s2
            if error < 0.0:
                self.integral_m_s2 = integral
        elif u < self.accel_min_m_s2:
            u = self.accel_min_m_s2
            if error > 0.0:
                self.integral_m_s2 = integral
        else:
            self.integral_m_s2 = integral
        return u
