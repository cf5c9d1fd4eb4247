"""The velocity setpoint the bridge sends (world frame, z up, SI)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class VelocityCommand:
    """Velocity setpoint in the world frame (z up) [m/s] and yaw rate [rad/s, CCW positive]."""

    vx_m_s: float = 0.0
    vy_m_s: float = 0.0
    vz_m_s: float = 0.0
    yaw_rate_rad_s: float = 0.0


HOLD = VelocityCommand()
