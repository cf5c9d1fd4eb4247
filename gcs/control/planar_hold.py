"""x-y position hold and yaw hold on the SLAM pose (thesis eqs. 5.2-5.5)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from plugins.detectors.sampled_rate import SampledRate


@dataclass(frozen=True, slots=True)
class PathPoint:
    """Where the x-y hold is at a plan time: offset from the hold point taken at the first
    control step [m] and its feed-forward velocity [m/s], both in the SLAM frame."""

    offset_xy_m: tuple[float, float] = (0.0, 0.0)
    velocity_xy_m_s: tuple[float, float] = (0.0, 0.0)


STAY = PathPoint()
"""Hold the point where control started."""


def wrap_angle(a_rad: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    return math.atan2(math.sin(a_rad), math.cos(a_rad))


def world_to_heading_frame(vx_m_s: float, vy_m_s: float, yaw_rad: float) -> tuple[float, float]:
    """Thesis eq. (5.5): rotate a world x-y vector into the vehicle's heading frame.

    F = |u|, u_xb = F cos(atan2(u_y, u_x) - psi), u_yb = F sin(atan2(u_y, u_x) - psi).
    This removes any yaw offset between the SLAM frame and the autopilot's local frame.
    """
    f = math.hypot(vx_m_s, vy_m_s)
    heading = math.atan2(vy_m_s, vx_m_s) - yaw_rad
    return f * math.cos(heading), f * math.sin(heading)


class AxisPD:
    """PD_{kp,kd}(c; t) of eq. (5.2) with the derivative over real timestamps [unit/s]."""

    def __init__(self, kp: float, kd: float, angular: bool = False) -> None:
        self.kp, self.kd, self.angular = kp, kd, angular
        self._rate = SampledRate()

    def reset(self) -> None:
        self._rate.reset()

    def update(self, t_s: float, reference: float, measured: float) -> float:
        e = reference - measured
        if self.angular:
            e = wrap_angle(e)
        return self.kp * e + self.kd * self._rate.update(t_s, e)


class PlanarHold:
    """Holds x, y [m] and yaw [rad] of the SLAM pose; gains of eqs. (5.3)-(5.4).

    Returns world-frame (SLAM frame) vx, vy [m/s] and a yaw rate [rad/s].
    """

    def __init__(
        self, kp_xy: float = 0.5, kd_xy: float = 0.1, kp_yaw: float = 0.15, kd_yaw: float = 0.01
    ) -> None:
        self.x = AxisPD(kp_xy, kd_xy)
        self.y = AxisPD(kp_xy, kd_xy)
        self.yaw = AxisPD(kp_yaw, kd_yaw, angular=True)

    def reset(self) -> None:
        for axis in (self.x, self.y, self.yaw):
            axis.reset()

    def update(
        self,
        t_s: float,
        ref_xy_yaw: tuple[float, float, float],
        pose_xy_yaw: tuple[float, float, float],
    ) -> tuple[float, float, float]:
        return (
            self.x.update(t_s, ref_xy_yaw[0], pose_xy_yaw[0]),
            self.y.update(t_s, ref_xy_yaw[1], pose_xy_yaw[1]),
            self.yaw.update(t_s, ref_xy_yaw[2], pose_xy_yaw[2]),
        )
