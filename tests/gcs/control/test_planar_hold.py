"""x-y / yaw hold (thesis eqs. 5.2-5.5)."""

import math

import pytest

from gcs.control.planar_hold import PlanarHold, world_to_heading_frame, wrap_angle


def test_eq_5_5_rotates_world_vector_into_heading_frame() -> None:
    # facing +y (yaw 90 deg): a world +y command is straight ahead, world +x is to the right (-y_b)
    assert world_to_heading_frame(0.0, 1.0, math.pi / 2) == pytest.approx((1.0, 0.0), abs=1e-12)
    assert world_to_heading_frame(1.0, 0.0, math.pi / 2) == pytest.approx((0.0, -1.0), abs=1e-12)
    bx, by = world_to_heading_frame(0.3, -0.4, 0.7)
    assert math.hypot(bx, by) == pytest.approx(0.5)


def test_hold_pushes_back_towards_reference_with_eq_5_3_gains() -> None:
    hold = PlanarHold()
    vx, vy, r = hold.update(0.0, (0.0, 0.0, 0.0), (0.2, -0.1, 0.0))
    assert vx == pytest.approx(-0.5 * 0.2) and vy == pytest.approx(0.5 * 0.1) and r == 0.0
    # moving away at 0.1 m/s in x adds the derivative term kd * de/dt = 0.1 * (-0.1)
    vx, _, _ = hold.update(1.0, (0.0, 0.0, 0.0), (0.3, -0.1, 0.0))
    assert vx == pytest.approx(-0.5 * 0.3 + 0.1 * -0.1)


def test_yaw_error_is_wrapped() -> None:
    hold = PlanarHold()
    _, _, r = hold.update(0.0, (0.0, 0.0, math.radians(170)), (0.0, 0.0, math.radians(-170)))
    assert r == pytest.approx(0.15 * math.radians(-20))
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi)
