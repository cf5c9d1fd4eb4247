"""Flight behaviours of the autopilot (take-off, hold, velocity, land) on top of the vehicle's
velocity interface. World frame z up; altitude is what the autopilot believes (its estimate,
with the faulty altimeter), never the truth: a real autopilot cannot see the truth either.

Both personalities drive the same director; they differ only in which mode selects which
behaviour and in their timeouts and failsafes.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any


class Behaviour(enum.Enum):
    IDLE = "idle"
    TAKEOFF = "takeoff"
    HOLD = "hold"
    VELOCITY = "velocity"
    LAND = "land"


class Event(enum.Enum):
    TAKEOFF_COMPLETE = "takeoff complete"
    TOUCHDOWN = "touchdown"


@dataclass(frozen=True, slots=True)
class VelocityTarget:
    """A velocity setpoint in the world frame (z up) [m/s], with an optional heading [rad,
    counter-clockwise about z up] or yaw rate [rad/s]; ``t_s`` = simulation time received."""

    t_s: float
    vel_m_s: tuple[float, float, float]
    yaw_rad: float | None = None
    yaw_rate_rad_s: float | None = None


@dataclass(slots=True)
class Limits:
    """Speed limits the autopilot applies before the inner loops (PX4 MPC_*, ArduPilot WPNAV_*).

    Hold and yaw gains are proportional [1/s]; ``takeoff_acceptance_m`` ends a take-off; a hold
    first brakes (zero velocity) until slower than ``brake_done_m_s``, as PX4 and ArduPilot do."""

    max_vxy_m_s: float
    max_vz_up_m_s: float
    max_vz_down_m_s: float
    takeoff_speed_m_s: float
    land_speed_m_s: float
    max_yaw_rate_rad_s: float
    hold_kp_xy_per_s: float = 0.95
    hold_kp_z_per_s: float = 1.0
    yaw_kp_per_s: float = 2.0
    takeoff_acceptance_m: float = 0.1
    brake_done_m_s: float = 0.05
    ground_push_m_s: float = 0.3

    @classmethod
    def from_settings(cls, settings: Any) -> Limits:
        inner, ap = settings.inner_loop, settings.autopilot
        return cls(
            max_vxy_m_s=inner.max_vxy_m_s,
            max_vz_up_m_s=inner.max_vz_m_s,
            max_vz_down_m_s=inner.max_vz_m_s,
            takeoff_speed_m_s=min(ap.takeoff_speed_m_s, inner.max_vz_m_s),
            land_speed_m_s=min(ap.land_speed_m_s, inner.max_vz_m_s),
            max_yaw_rate_rad_s=math.radians(inner.max_yaw_rate_deg_s),
        )


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def wrap_pi(angle_rad: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


class FlightDirector:
    """Runs one behaviour at a time and feeds the vehicle a velocity target every update."""

    def __init__(self, vehicle: Any, limits: Limits) -> None:
        self.vehicle = vehicle
        self.limits = limits
        self.behaviour = Behaviour.IDLE
        self.target: VelocityTarget | None = None
        self._goal_m = (0.0, 0.0, 0.0)
        self._braking = False
        self._touched_down = False

    # -- behaviour selection ------------------------------------------------------------------

    def _estimate_pos(self) -> tuple[float, float, float]:
        p = self.vehicle.estimate.pos_m
        return float(p[0]), float(p[1]), float(p[2])

    def idle(self) -> None:
        """Stay on the ground (push down gently so the loops do not lift off)."""
        self.behaviour = Behaviour.IDLE

    def takeoff(self, altitude_m: float) -> None:
        """Climb to ``altitude_m`` above the take-off point (on the autopilot's altitude)."""
        x, y, _ = self._estimate_pos()
        self._goal_m = (x, y, altitude_m)
        self.behaviour = Behaviour.TAKEOFF

    def hold(self, altitude_m: float | None = None) -> None:
        """Brake to a stop, then hold that position (at the current or the given altitude)."""
        x, y, z = self._estimate_pos()
        self._goal_m = (x, y, z if altitude_m is None else altitude_m)
        self._braking = True
        self.behaviour = Behaviour.HOLD

    def follow(self, target: VelocityTarget | None) -> None:
        """Track velocity targets; ``None`` (or a zero target) stops the vehicle."""
        self.target = target
        self.behaviour = Behaviour.VELOCITY

    def land(self) -> None:
        """Descend at the landing speed over the current x, y until touchdown."""
        x, y, _ = self._estimate_pos()
        self._goal_m = (x, y, 0.0)
        self._touched_down = False
        self.behaviour = Behaviour.LAND

    # -- control --------------------------------------------------------------------------------

    def _hold_xy(self, x: float, y: float) -> tuple[float, float]:
        lim = self.limits
        vx = lim.hold_kp_xy_per_s * (self._goal_m[0] - x)
        vy = lim.hold_kp_xy_per_s * (self._goal_m[1] - y)
        norm = math.hypot(vx, vy)
        if norm > lim.max_vxy_m_s:
            vx, vy = vx * lim.max_vxy_m_s / norm, vy * lim.max_vxy_m_s / norm
        return vx, vy

    def _brake_or_hold_xy(self, x: float, y: float) -> tuple[float, float]:
        """Zero horizontal velocity until slower than ``brake_done_m_s``, then hold there."""
        if self._braking:
            vel = self.vehicle.estimate.vel_m_s
            if math.hypot(float(vel[0]), float(vel[1])) > self.limits.brake_done_m_s:
                return 0.0, 0.0
            self._braking = False
            self._goal_m = (x, y, self._goal_m[2])
        return self._hold_xy(x, y)

    def _velocity_command(self) -> tuple[tuple[float, float, float], float]:
        lim, est = self.limits, self.vehicle.estimate
        if self.target is None:
            return (0.0, 0.0, 0.0), 0.0
        vx, vy, vz = self.target.vel_m_s
        norm = math.hypot(vx, vy)
        if norm > lim.max_vxy_m_s:
            vx, vy = vx * lim.max_vxy_m_s / norm, vy * lim.max_vxy_m_s / norm
        vz = _clamp(vz, -lim.max_vz_down_m_s, lim.max_vz_up_m_s)
        if self.target.yaw_rad is not None:
            rate = lim.yaw_kp_per_s * wrap_pi(self.target.yaw_rad - est.yaw_rad)
        else:
            rate = self.target.yaw_rate_rad_s or 0.0
        return (vx, vy, vz), _clamp(rate, -lim.max_yaw_rate_rad_s, lim.max_yaw_rate_rad_s)

    def update(self) -> Event | None:
        """Send this instant's velocity target to the vehicle; report a finished phase."""
        v, lim = self.vehicle, self.limits
        if not v.armed:
            return None
        x, y, z = self._estimate_pos()
        event = None
        rate = 0.0
        b = self.behaviour
        if b is Behaviour.TAKEOFF:
            vx, vy = self._hold_xy(x, y)
            err = self._goal_m[2] - z
            if err <= lim.takeoff_acceptance_m and not v.on_ground:
                self.hold(self._goal_m[2])
                event = Event.TAKEOFF_COMPLETE
                cmd = (vx, vy, 0.0)
            else:
                climb = lim.takeoff_speed_m_s
                cmd = (vx, vy, _clamp(lim.hold_kp_z_per_s * err, 0.25 * climb, climb))
        elif b is Behaviour.HOLD:
            if v.on_ground:  # holding never lifts off, whatever the altimeter says
                cmd = (0.0, 0.0, -lim.ground_push_m_s)
            else:
                vx, vy = self._brake_or_hold_xy(x, y)
                vz = lim.hold_kp_z_per_s * (self._goal_m[2] - z)
                cmd = (vx, vy, _clamp(vz, -lim.max_vz_down_m_s, lim.max_vz_up_m_s))
        elif b is Behaviour.VELOCITY:
            cmd, rate = self._velocity_command()
            if v.on_ground and cmd[2] <= 0.0:  # only a climb command lifts off
                cmd, rate = (0.0, 0.0, -lim.ground_push_m_s), 0.0
        elif b is Behaviour.LAND:
            vx, vy = self._hold_xy(x, y)
            cmd = (vx, vy, -lim.land_speed_m_s)
            if v.on_ground and not self._touched_down:
                self._touched_down = True
                event = Event.TOUCHDOWN
        else:
            cmd = (0.0, 0.0, -lim.ground_push_m_s if v.on_ground else 0.0)
        v.set_velocity_target(cmd, rate)
        return event
