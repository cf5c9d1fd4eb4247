"""Velocity loops of the simulated autopilot: world-frame velocity target -> desired thrust
vector for the attitude loop. World frame, z up.

Vertical: the PI of thesis eq. (5.23) on the ALTIMETER reading (``core.vertical_pi``), so the
vehicle obeys a faulty altitude. Its output is not clipped: the rotors saturate physically in
the mixer, and an anti-windup freeze would swallow the one-sample spike of d/dt y_r that a
fault step causes, whose integral (ki * delta) is what moves the vehicle by -delta (the
thesis's finding: an upward fault makes the vehicle descend).

Horizontal: a PI on the autopilot's horizontal velocity estimate. With mass and gravity
compensated (thesis eq. 5.9) the desired thrust vector is ``m (a_x, a_y, a_z + g)``; its tilt
is limited to ``max_tilt_deg`` by shrinking the horizontal part, and the horizontal
integrator holds while the tilt limit is active (no wind-up).

While landed the loops behave like a real autopilot's after its land detector: without a climb
target the rotors idle (``MIN_VERTICAL_THRUST_G`` of the weight; ground effect must not lift the
vehicle off by itself) with the integrators reset; a climb target runs the vertical PI for the
take-off. The horizontal loop stays idle until the vehicle is airborne, so nothing winds up.
"""

from __future__ import annotations

import math

from core.vehicle_settings import InnerLoopSettings, VehicleSettings
from core.vertical_pi import VerticalVelocityPI

MIN_VERTICAL_THRUST_G = 0.1
"""The vertical thrust component asked for never drops below this fraction of the weight, so
the thrust direction stays defined and tilt authority remains during fast descents; it is
also the idle thrust while landed."""


class VelocityController:
    """Vertical PI on the altimeter + horizontal PI on the velocity estimate, at ``rate_hz``."""

    def __init__(self, inner: InnerLoopSettings, vehicle: VehicleSettings) -> None:
        self.vertical = VerticalVelocityPI(
            kp=inner.kp_vz, ki=inner.ki_vz, max_vz_m_s=inner.max_vz_m_s
        )
        self.kp_xy = inner.kp_vxy
        self.ki_xy = inner.ki_vxy
        self.max_vxy_m_s = inner.max_vxy_m_s
        self.max_vz_m_s = inner.max_vz_m_s
        self.tan_max_tilt = math.tan(math.radians(inner.max_tilt_deg))
        self.mass_kg = vehicle.mass_kg
        self.gravity_m_s2 = vehicle.gravity_m_s2
        self.integral_x = 0.0
        self.integral_y = 0.0

    def reset(self, trim_accel_m_s2: float = 0.0) -> None:
        """Zero the horizontal integrators; start the vertical one at ``trim_accel_m_s2``
        [m/s^2] (the output that holds the vehicle at rest, e.g. less than 0 in GE)."""
        self.vertical.reset(trim_accel_m_s2=trim_accel_m_s2)
        self.integral_x = self.integral_y = 0.0

    def clip_target(self, vx: float, vy: float, vz: float) -> tuple[float, float, float]:
        """A velocity target [m/s] within ``max_vxy_m_s`` (horizontal norm) and ``max_vz_m_s``."""
        speed = math.hypot(vx, vy)
        if speed > self.max_vxy_m_s:
            s = self.max_vxy_m_s / speed
            vx, vy = vx * s, vy * s
        return vx, vy, min(max(vz, -self.max_vz_m_s), self.max_vz_m_s)

    def update(
        self,
        dt_s: float,
        target_m_s: tuple[float, float, float],
        vxy_estimate_m_s: tuple[float, float],
        altimeter_m: float,
        landed: bool,
    ) -> tuple[float, float, float]:
        """Desired world thrust vector [N] for one loop period ``dt_s``."""
        m, g = self.mass_kg, self.gravity_m_s2
        if landed:
            self.integral_x = self.integral_y = 0.0
            if target_m_s[2] <= 0.0:
                self.vertical.reset()
                return 0.0, 0.0, MIN_VERTICAL_THRUST_G * m * g
            az = self.vertical.update(target_m_s[2], altimeter_m, dt_s)
            return 0.0, 0.0, max(m * (az + g), MIN_VERTICAL_THRUST_G * m * g)
        az = self.vertical.update(target_m_s[2], altimeter_m, dt_s)
        fz = max(m * (az + g), MIN_VERTICAL_THRUST_G * m * g)
        ex = target_m_s[0] - vxy_estimate_m_s[0]
        ey = target_m_s[1] - vxy_estimate_m_s[1]
        ix, iy = self.integral_x + ex * dt_s, self.integral_y + ey * dt_s
        fx = m * (self.kp_xy * ex + self.ki_xy * ix)
        fy = m * (self.kp_xy * ey + self.ki_xy * iy)
        f_xy = math.hypot(fx, fy)
        f_xy_max = fz * self.tan_max_tilt
        if f_xy > f_xy_max:
            s = f_xy_max / f_xy
            fx, fy = fx * s, fy * s
        else:
            self.integral_x, self.integral_y = ix, iy
        return fx, fy, fz
