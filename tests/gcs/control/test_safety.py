"""The safety guard: clamps and watchdogs that no controller plugin can bypass."""

import math

import pytest

from core.settings import SafetySettings
from gcs.control.safety import GuardAction, SafetyGuard
from gcs.link.api import VelocitySetpoint


@pytest.fixture
def guard() -> SafetyGuard:
    return SafetyGuard(
        SafetySettings(
            min_altitude_m=0.2,
            max_altitude_m=2.0,
            max_vz_m_s=0.5,
            max_vxy_m_s=0.4,
            vision_timeout_s=0.5,
            link_timeout_s=1.0,
            land_timeout_s=3.0,
        )
    )


def test_speed_clamps(guard: SafetyGuard) -> None:
    out = guard.apply(10.0, VelocitySetpoint(3.0, 4.0, -2.0, yaw_rate_rad_s=0.1), 1.0, 9.95, 9.99)
    assert out.action is GuardAction.FLY
    assert out.command.vz_m_s == pytest.approx(-0.5)
    assert math.hypot(out.command.vx_m_s, out.command.vy_m_s) == pytest.approx(0.4)
    assert out.command.vx_m_s / out.command.vy_m_s == pytest.approx(3.0 / 4.0)


def test_altitude_envelope_blocks_moving_outwards(guard: SafetyGuard) -> None:
    low = guard.apply(1.0, VelocitySetpoint(vz_m_s=-0.3), 0.15, 0.99, 0.99)
    assert low.command.vz_m_s == 0.0
    climb_from_low = guard.apply(1.0, VelocitySetpoint(vz_m_s=0.3), 0.15, 0.99, 0.99)
    assert climb_from_low.command.vz_m_s == pytest.approx(0.3)
    high = guard.apply(1.0, VelocitySetpoint(vz_m_s=0.3), 2.5, 0.99, 0.99)
    assert high.command.vz_m_s == 0.0


def test_non_finite_wish_becomes_zero(guard: SafetyGuard) -> None:
    out = guard.apply(
        1.0,
        VelocitySetpoint(math.nan, math.inf, -math.inf, yaw_rate_rad_s=math.nan),
        1.0,
        0.99,
        0.99,
    )
    assert out.command == VelocitySetpoint(0.0, 0.0, 0.0, 0.0)


def test_vision_loss_holds_then_lands_and_landing_latches(guard: SafetyGuard) -> None:
    wish = VelocitySetpoint(vz_m_s=0.2)
    assert guard.apply(1.0, wish, 1.0, 0.9, 0.99).action is GuardAction.FLY
    held = guard.apply(1.6, wish, 1.0, 0.9, 1.59)
    assert held.action is GuardAction.HOLD and held.command.vz_m_s == 0.0
    assert "vision" in held.reason
    assert guard.apply(4.5, wish, 1.0, 0.9, 4.49).action is GuardAction.HOLD
    assert guard.apply(4.7, wish, 1.0, 0.9, 4.69).action is GuardAction.LAND
    # vision comes back: landing stays latched
    assert guard.apply(5.0, wish, 1.0, 4.99, 4.99).action is GuardAction.LAND


def test_hold_is_released_when_vision_returns_before_the_land_timeout(guard: SafetyGuard) -> None:
    wish = VelocitySetpoint(vz_m_s=0.2)
    assert guard.apply(2.0, wish, 1.0, 1.0, 1.99).action is GuardAction.HOLD
    resumed = guard.apply(2.5, wish, 1.0, 2.45, 2.49)
    assert resumed.action is GuardAction.FLY and resumed.command.vz_m_s == pytest.approx(0.2)
    # a new outage starts a new land timer
    assert guard.apply(3.5, wish, 1.0, 2.45, 3.49).action is GuardAction.HOLD
    assert guard.apply(6.0, wish, 1.0, 2.45, 5.99).action is GuardAction.HOLD


def test_link_loss_holds(guard: SafetyGuard) -> None:
    out = guard.apply(5.0, VelocitySetpoint(vz_m_s=0.2), 1.0, 4.99, 3.5)
    assert out.action is GuardAction.HOLD and "link" in out.reason
    assert guard.apply(0.0, VelocitySetpoint(), 1.0, 0.0, None).action is GuardAction.HOLD
