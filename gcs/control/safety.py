"""Clamps and watchdogs applied to every command after the controller plugin.

Order: watchdog (vision / link freshness) -> altitude envelope -> speed clamps. A lost vision
or link gives HOLD (zero velocity); HOLD that lasts ``land_timeout_s`` latches LAND.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from core.settings import SafetySettings
from gcs.link.api import HOLD, VelocitySetpoint


class GuardAction(StrEnum):
    FLY = "fly"
    HOLD = "hold"
    LAND = "land"


@dataclass(frozen=True, slots=True)
class GuardedCommand:
    command: VelocitySetpoint
    action: GuardAction
    reason: str = ""


class SafetyGuard:
    """Turns a controller's wish into a command that is safe to send.

    ``apply`` takes the time now, the wished command, the best altitude estimate [m] (vision,
    or None when unknown) and the times the last vision pose and the last vehicle message
    arrived (None = never).
    """

    def __init__(self, settings: SafetySettings) -> None:
        self.s = settings
        self._hold_since: float | None = None
        self._landing = False

    @property
    def landing(self) -> bool:
        return self._landing

    def apply(
        self,
        t_s: float,
        wish: VelocitySetpoint,
        altitude_m: float | None,
        vision_t_s: float | None,
        link_t_s: float | None,
    ) -> GuardedCommand:
        if self._landing:
            return GuardedCommand(HOLD, GuardAction.LAND, "landing latched")
        reason = self._stale(t_s, vision_t_s, link_t_s)
        if reason:
            if self._hold_since is None:
                self._hold_since = t_s
            if t_s - self._hold_since >= self.s.land_timeout_s:
                self._landing = True
                return GuardedCommand(
                    HOLD, GuardAction.LAND, f"{reason} for {self.s.land_timeout_s} s"
                )
            return GuardedCommand(HOLD, GuardAction.HOLD, reason)
        self._hold_since = None
        return GuardedCommand(self._clamp(wish, altitude_m), GuardAction.FLY)

    def _stale(self, t_s: float, vision_t_s: float | None, link_t_s: float | None) -> str:
        if link_t_s is None or t_s - link_t_s > self.s.link_timeout_s:
            return "vehicle link lost"
        if vision_t_s is None or t_s - vision_t_s > self.s.vision_timeout_s:
            return "vision lost"
        return ""

    def _clamp(self, wish: VelocitySetpoint, altitude_m: float | None) -> VelocitySetpoint:
        vz = _finite(wish.vz_m_s)
        if altitude_m is not None:
            if altitude_m <= self.s.min_altitude_m:
                vz = max(vz, 0.0)
            if altitude_m >= self.s.max_altitude_m:
                vz = min(vz, 0.0)
        vz = max(-self.s.max_vz_m_s, min(self.s.max_vz_m_s, vz))
        vx, vy = _finite(wish.vx_m_s), _finite(wish.vy_m_s)
        speed = math.hypot(vx, vy)
        if speed > self.s.max_vxy_m_s:
            vx, vy = vx * self.s.max_vxy_m_s / speed, vy * self.s.max_vxy_m_s / speed
        yaw_rate = None if wish.yaw_rate_rad_s is None else _finite(wish.yaw_rate_rad_s)
        yaw = wish.yaw_rad if wish.yaw_rad is None or math.isfinite(wish.yaw_rad) else None
        return VelocitySetpoint(vx, vy, vz, yaw_rate_rad_s=yaw_rate, yaw_rad=yaw)


def _finite(value: float) -> float:
    """NaN/inf from a misbehaving plugin become 0 (hold) rather than reaching the vehicle."""
    return value if math.isfinite(value) else 0.0
