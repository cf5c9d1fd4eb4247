"""Reduced z-axis vehicle (thesis eqs. 5.8/5.9) with ground-effect thrust (eq. 5.36).

zddot = (u_v + g) * T_IGE/T_OGE(z) - g: the inner loop's commanded acceleration u_v becomes
the thrust u_z = m (u_v + g) out of ground effect, scaled by the GE ratio at the rotor height
z. RK4 at a fixed physics step (1 ms) between inner-loop updates (10 ms). Plain float math:
the GE ratio is read from a table sampled once from the plugin.

Optional parts of the thesis author's Simulink model (``qr_vert_ctrl.slx`` in
github.com/AMatusV/mrotor-sfaults-control, read for Table 5.4; all off by default): a
first-order low-pass filter on the velocity reference (time constant ``vref_filter_s``), a
first-order actuator lag on the thrust (``actuator_lag_s``), linear drag b vz
(``drag_n_s_m``), and start-up from zero thrust and zero integral (``trimmed`` = False, the
blocks' zero initial conditions) instead of a trimmed hover.
"""

from __future__ import annotations

import math

import numpy as np

from core.vertical_pi import VerticalVelocityPI
from plugins.base import GroundEffectModel
from sitl.altimeter import Altimeter


class GroundEffectTable:
    """T_IGE/T_OGE of ``model`` at height z, linearly interpolated on a uniform grid.

    The grid (``step_m``, default 0.1 mm, up to ``z_max_m``) is evaluated once with the
    plugin; above ``z_max_m`` the plugin is called directly. Relative error ~1e-7 where the
    ratio is smooth, up to ~1e-4 in the one cell holding a model's clamp kink.
    """

    def __init__(self, model: GroundEffectModel, z_max_m: float = 4.0, step_m: float = 1e-4):
        self.model = model
        self.step_m = step_m
        self.z_max_m = z_max_m
        grid = np.arange(0.0, z_max_m + 2.0 * step_m, step_m)
        self._ratio = np.asarray(model.thrust_ratio(grid), dtype=np.float64).tolist()

    def ratio(self, z_m: float) -> float:
        if z_m >= self.z_max_m:
            return float(self.model.thrust_ratio(z_m))
        x = max(z_m, 0.0) / self.step_m
        i = int(x)
        lo = self._ratio[i]
        return lo + (self._ratio[i + 1] - lo) * (x - i)


class ReducedZVehicle:
    """Altitude z [m] (up, above the floor) and vz [m/s] of the thesis's z-axis model.

    One inner-loop period is ``sense()`` (altimeter reading y_r at the current time) then
    ``act(vz_cmd)`` (the PI of eq. 5.23 on y_r, then physics until the next period), so a
    lock-step runner can run the outer loop in between on the same-time measurements.
    The vehicle starts at rest at ``z0_m`` with the PI integral trimmed for hover in GE.
    The floor (z = 0) stops the vehicle.
    """

    def __init__(
        self,
        *,
        altimeter: Altimeter,
        inner: VerticalVelocityPI,
        ground_effect: GroundEffectModel,
        z0_m: float,
        mass_kg: float,
        gravity_m_s2: float = 9.81,
        max_thrust_n: float,
        inner_period_s: float = 0.01,
        physics_dt_s: float = 0.001,
        vref_filter_s: float = 0.0,
        actuator_lag_s: float = 0.0,
        drag_n_s_m: float = 0.0,
        trimmed: bool = True,
    ) -> None:
        n_sub = round(inner_period_s / physics_dt_s)
        if n_sub < 1 or not math.isclose(n_sub * physics_dt_s, inner_period_s, rel_tol=1e-9):
            raise ValueError("inner_period_s must be a whole multiple of physics_dt_s")
        if not (z0_m >= 0.0 and mass_kg > 0.0 and max_thrust_n > 0.0):
            raise ValueError("need z0_m >= 0, mass_kg > 0 and max_thrust_n > 0")
        if not (vref_filter_s >= 0.0 and actuator_lag_s >= 0.0 and drag_n_s_m >= 0.0):
            raise ValueError("need vref_filter_s, actuator_lag_s and drag_n_s_m >= 0")
        self._vref_decay = math.exp(-inner_period_s / vref_filter_s) if vref_filter_s else 0.0
        self.actuator_lag_s = float(actuator_lag_s)
        self.drag_n_s_m = float(drag_n_s_m)
        self.altimeter = altimeter
        self.inner = inner
        self.ge = GroundEffectTable(ground_effect)
        self.mass_kg = mass_kg
        self.g = gravity_m_s2
        self.max_thrust_n = max_thrust_n
        self.inner_period_s = inner_period_s
        self._n_sub = n_sub
        self._h = physics_dt_s
        self.t_s = 0.0
        self._k = 0
        self.z_m = z0_m
        self.vz_m_s = 0.0
        self.y_r_m = z0_m
        self.u_v_m_s2 = self.g / self.ge.ratio(z0_m) - self.g if trimmed else 0.0
        self.thrust_n = self.mass_kg * (self.u_v_m_s2 + self.g)
        self.rotor_thrust_n = self.thrust_n if trimmed or not actuator_lag_s else 0.0
        self.vref_m_s = 0.0
        inner.reset(trim_accel_m_s2=self.u_v_m_s2)

    @property
    def thrust_cmd(self) -> float:
        """Collective thrust command normalised by the maximum thrust (0-1)."""
        return self.thrust_n / self.max_thrust_n

    def sense(self) -> float:
        """Sample the altimeter at the current time; returns the inner-loop reading y_r [m]."""
        self.y_r_m = self.altimeter.sample(self.t_s, self.z_m, 0.0, self.vz_m_s)
        return self.y_r_m

    def act(self, vz_cmd_m_s: float) -> None:
        """Inner PI on the last reading (and the filtered reference), then integrate one
        inner period."""
        if self._vref_decay:  # the filter's output now; the held command drives it onward
            v_ref = self.vref_m_s
            self.vref_m_s = vz_cmd_m_s + (v_ref - vz_cmd_m_s) * self._vref_decay
        else:
            v_ref = vz_cmd_m_s
        self.u_v_m_s2 = self.inner.update(v_ref, self.y_r_m, self.inner_period_s)
        self.thrust_n = self.mass_kg * (self.u_v_m_s2 + self.g)
        if self.actuator_lag_s or self.drag_n_s_m:
            self._integrate_lagged(self.thrust_n)
        else:
            self._integrate(self.u_v_m_s2 + self.g)
        self._k += 1
        self.t_s = self._k * self.inner_period_s

    def _integrate(self, specific_thrust: float) -> None:
        g, h, ratio = self.g, self._h, self.ge.ratio
        z, v = self.z_m, self.vz_m_s
        for _ in range(self._n_sub):
            a1 = specific_thrust * ratio(z) - g
            z2, v2 = z + 0.5 * h * v, v + 0.5 * h * a1
            a2 = specific_thrust * ratio(z2) - g
            z3, v3 = z + 0.5 * h * v2, v + 0.5 * h * a2
            a3 = specific_thrust * ratio(z3) - g
            z4, v4 = z + h * v3, v + h * a3
            a4 = specific_thrust * ratio(z4) - g
            z += h * (v + 2.0 * v2 + 2.0 * v3 + v4) / 6.0
            v += h * (a1 + 2.0 * a2 + 2.0 * a3 + a4) / 6.0
            if z <= 0.0:
                z, v = 0.0, max(v, 0.0)
        self.z_m, self.vz_m_s = z, v

    def _integrate_lagged(self, thrust_cmd_n: float) -> None:
        """RK4 of (z, vz, rotor thrust) with the actuator lag and drag [m, m/s, N]."""
        g, h, ratio, m, b = self.g, self._h, self.ge.ratio, self.mass_kg, self.drag_n_s_m
        lag = self.actuator_lag_s

        def deriv(z: float, v: float, f: float) -> tuple[float, float, float]:
            thrust = f if lag else thrust_cmd_n
            df = (thrust_cmd_n - f) / lag if lag else 0.0
            return v, (thrust * ratio(z) - b * v) / m - g, df

        z, v, f = self.z_m, self.vz_m_s, self.rotor_thrust_n
        for _ in range(self._n_sub):
            k1 = deriv(z, v, f)
            k2 = deriv(z + 0.5 * h * k1[0], v + 0.5 * h * k1[1], f + 0.5 * h * k1[2])
            k3 = deriv(z + 0.5 * h * k2[0], v + 0.5 * h * k2[1], f + 0.5 * h * k2[2])
            k4 = deriv(z + h * k3[0], v + h * k3[1], f + h * k3[2])
            z += h * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]) / 6.0
            v += h * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]) / 6.0
            f += h * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]) / 6.0
            if z <= 0.0:
                z, v = 0.0, max(v, 0.0)
        self.z_m, self.vz_m_s, self.rotor_thrust_n = z, v, f
