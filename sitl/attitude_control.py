"""Attitude P and body-rate P loops of the simulated autopilot.

Input (from the velocity loops): a desired thrust vector in the world frame [N] and a yaw-rate
command [rad/s]. The attitude loop turns the tilt between the body +z axis and the desired
thrust direction into body-rate setpoints (gain ``kp_att`` [1/s]) and holds a heading that
integrates the yaw-rate command; the rate loop turns rate errors into body torques
(``kp_rate`` [N m / (rad/s)] roll/pitch, ``kp_yaw_rate`` yaw). Collective thrust is the desired
thrust vector projected on the current body +z (so a tilted vehicle keeps its vertical force).
Body frame FLU, quaternion [w, x, y, z] body -> world.
"""

from __future__ import annotations

import math

from core.vehicle_settings import InnerLoopSettings
from sitl.rigid_body import world_to_body

MAX_YAW_ERROR_RAD = 0.5
"""The heading setpoint is kept within this of the actual heading (no yaw wind-up)."""


def wrap_pi(angle_rad: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def yaw_of(qw: float, qx: float, qy: float, qz: float) -> float:
    """Heading [rad] of a [w, x, y, z] quaternion (ZYX yaw)."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


class AttitudeController:
    """Tilt + heading P loop feeding a body-rate P loop; outputs thrust [N] and torques [N m]."""

    def __init__(self, inner: InnerLoopSettings) -> None:
        self.kp_att = inner.kp_att
        self.kp_rate = inner.kp_rate
        self.kp_yaw_rate = inner.kp_yaw_rate
        self.max_yaw_rate_rad_s = math.radians(inner.max_yaw_rate_deg_s)
        self.thrust_world_n = (0.0, 0.0, 0.0)
        self.yaw_rate_cmd_rad_s = 0.0
        self.yaw_sp_rad = 0.0

    def reset(self, yaw_rad: float) -> None:
        """Hold the current heading, zero thrust target."""
        self.thrust_world_n = (0.0, 0.0, 0.0)
        self.yaw_rate_cmd_rad_s = 0.0
        self.yaw_sp_rad = yaw_rad

    def hold_heading(self, yaw_rad: float) -> None:
        """Make ``yaw_rad`` the heading setpoint (while landed the heading cannot be corrected)."""
        self.yaw_sp_rad = yaw_rad

    def set_target(self, thrust_world_n: tuple[float, float, float], yaw_rate_rad_s: float) -> None:
        """Desired world thrust vector [N] and yaw-rate command [rad/s] (clipped to the limit)."""
        self.thrust_world_n = thrust_world_n
        lim = self.max_yaw_rate_rad_s
        self.yaw_rate_cmd_rad_s = min(max(yaw_rate_rad_s, -lim), lim)

    def update(
        self,
        dt_s: float,
        q: tuple[float, float, float, float],
        gyro_rad_s: tuple[float, float, float] | list[float],
    ) -> tuple[float, float, float, float]:
        """One attitude + rate step: (collective thrust [N], torque x, y, z [N m])."""
        qw, qx, qy, qz = q
        fx, fy, fz = self.thrust_world_n
        # Current body +z axis in the world.
        bx = 2.0 * (qx * qz + qw * qy)
        by = 2.0 * (qy * qz - qw * qx)
        bz = 1.0 - 2.0 * (qx * qx + qy * qy)
        thrust_n = max(fx * bx + fy * by + fz * bz, 0.0)
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        if norm > 0.0:
            dx, dy, dz = fx / norm, fy / norm, fz / norm
        else:
            dx, dy, dz = 0.0, 0.0, 1.0
        # Tilt error: rotation axis b x d (|.| = sin of the tilt error), in body axes.
        ex, ey, _ = world_to_body(q, (by * dz - bz * dy, bz * dx - bx * dz, bx * dy - by * dx))
        yaw = yaw_of(qw, qx, qy, qz)
        self.yaw_sp_rad = wrap_pi(self.yaw_sp_rad + self.yaw_rate_cmd_rad_s * dt_s)
        yaw_err = wrap_pi(self.yaw_sp_rad - yaw)
        if abs(yaw_err) > MAX_YAW_ERROR_RAD:
            yaw_err = math.copysign(MAX_YAW_ERROR_RAD, yaw_err)
            self.yaw_sp_rad = wrap_pi(yaw + yaw_err)
        rate_x = self.kp_att * ex
        rate_y = self.kp_att * ey
        rate_z = self.kp_att * yaw_err + self.yaw_rate_cmd_rad_s
        return (
            thrust_n,
            self.kp_rate * (rate_x - gyro_rad_s[0]),
            self.kp_rate * (rate_y - gyro_rad_s[1]),
            self.kp_yaw_rate * (rate_z - gyro_rad_s[2]),
        )
