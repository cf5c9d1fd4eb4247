"""Pinhole model and pitched mount: frames, projection, ground-ray intersection (eq. 2.8)."""

import math

import numpy as np
import pytest

from core.camera.model import CameraModel, quat_to_rotation
from core.vehicle_settings import CameraSettings

LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


def yaw_quat(yaw_rad: float) -> np.ndarray:
    return np.array([math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2)])


def test_intrinsics_from_hfov() -> None:
    cam = CameraModel(width_px=320, height_px=240, hfov_deg=90.0)
    assert cam.focal_px == pytest.approx(160.0)
    assert cam.k[0, 2] == pytest.approx(159.5) and cam.k[1, 2] == pytest.approx(119.5)
    assert cam.vfov_deg == pytest.approx(math.degrees(2 * math.atan(120 / 160)))


def test_from_settings_uses_every_geometric_field() -> None:
    s = CameraSettings(width_px=640, height_px=480, hfov_deg=60.0, pitch_deg=-45.0)
    s.offset_body_m = (0.1, 0.0, -0.02)
    cam = CameraModel.from_settings(s)
    assert (cam.width_px, cam.height_px, cam.hfov_deg, cam.pitch_deg) == (640, 480, 60.0, -45.0)
    assert cam.offset_body_m == (0.1, 0.0, -0.02)


def test_straight_down_camera_sees_the_point_below_at_the_principal_point() -> None:
    cam = CameraModel(pitch_deg=-90.0)
    extr = cam.world_to_camera([1.0, 2.0, 1.5], LEVEL)
    uv, depth = cam.project([[1.0, 2.0, 0.0]], extr)
    np.testing.assert_allclose(uv[0], cam.k[:2, 2], atol=1e-9)
    assert depth[0] == pytest.approx(1.5)
    # body forward (+x) is the image top, body left (+y) is the image left
    uv_fwd, _ = cam.project([[1.3, 2.0, 0.0]], extr)
    uv_left, _ = cam.project([[1.0, 2.3, 0.0]], extr)
    assert uv_fwd[0, 1] < cam.k[1, 2] and uv_fwd[0, 0] == pytest.approx(cam.k[0, 2])
    assert uv_left[0, 0] < cam.k[0, 2] and uv_left[0, 1] == pytest.approx(cam.k[1, 2])


def test_default_mount_looks_down_and_slightly_forward() -> None:
    cam = CameraModel()
    extr = cam.world_to_camera([0.0, 0.0, 1.0], LEVEL)
    axis_world = extr.r_cw.T @ [0.0, 0.0, 1.0]
    elevation = math.degrees(math.asin(axis_world[2]))
    assert elevation == pytest.approx(-83.0)
    assert axis_world[0] > 0 and abs(axis_world[1]) < 1e-12
    # the optical axis hits the floor h / tan(83 deg) ahead
    hit, _ = cam.intersect_plane(cam.k[:2, 2], extr)
    assert hit[0, 0] == pytest.approx(1.0 / math.tan(math.radians(83.0)))


def test_yaw_and_offset_move_the_camera_with_the_body() -> None:
    cam = CameraModel(offset_body_m=(0.1, 0.0, -0.05))
    extr = cam.world_to_camera([2.0, 0.0, 1.0], yaw_quat(math.pi / 2))
    np.testing.assert_allclose(extr.centre_m, [2.0, 0.1, 0.95], atol=1e-12)


def test_quaternion_is_normalised_and_checked() -> None:
    np.testing.assert_allclose(quat_to_rotation([2.0, 0.0, 0.0, 0.0]), np.eye(3))
    with pytest.raises(ValueError, match="quaternion"):
        quat_to_rotation([0.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_project_then_intersect_round_trip(seed: int) -> None:
    rng = np.random.default_rng(seed)
    cam = CameraModel()
    q = rng.normal(size=4) * [1.0, 0.1, 0.1, 1.0]
    extr = cam.world_to_camera([0.3, -0.2, 1.2], q)
    uv = rng.uniform([0, 0], [319, 239], (50, 2))
    pts, depth = cam.intersect_plane(uv, extr, plane_z_m=0.4)
    ok = np.isfinite(depth)
    assert ok.sum() > 40
    np.testing.assert_allclose(pts[ok, 2], 0.4, atol=1e-12)
    uv_back, depth_back = cam.project(pts[ok], extr)
    np.testing.assert_allclose(uv_back, uv[ok], atol=1e-9)
    np.testing.assert_allclose(depth_back, depth[ok], rtol=1e-12)


def test_points_behind_the_camera_do_not_project() -> None:
    cam = CameraModel(pitch_deg=-90.0)
    extr = cam.world_to_camera([0.0, 0.0, 1.0], LEVEL)
    uv, depth = cam.project([[0.0, 0.0, 2.0]], extr)
    assert depth[0] < 0 and np.all(np.isnan(uv))


def test_ground_depth_is_thesis_eq_2_8() -> None:
    """d = n'n / (l'n) = h / (cos a + sin a (v - cy) / f), a = mount angle from the vertical.

    (The thesis' image y axis points the other way, hence (y0 - y) there.)
    """
    cam = CameraModel()
    h = 0.8
    depth = cam.ground_depth(h)
    assert depth.shape == (240, 320)
    a = math.radians(90.0 + cam.pitch_deg)
    v = np.arange(240)[:, None] * np.ones((1, 320))
    expected = h / (math.cos(a) + math.sin(a) * (v - cam.k[1, 2]) / cam.focal_px)
    np.testing.assert_allclose(depth, expected, rtol=1e-12)


def test_ground_depth_is_nan_above_the_horizon() -> None:
    cam = CameraModel(pitch_deg=-10.0)
    depth = cam.ground_depth(1.0)
    assert np.all(np.isnan(depth[0])) and np.all(np.isfinite(depth[-1]))


def test_full_mount_roll_and_yaw() -> None:
    """Yaw swings the optical axis about the body z axis; roll turns the image about it."""
    base = CameraModel(pitch_deg=-90.0)
    yawed = CameraModel(pitch_deg=-30.0, yaw_deg=90.0)
    rolled = CameraModel(pitch_deg=-90.0, roll_deg=90.0)
    for cam in (base, yawed, rolled):
        assert np.allclose(cam.r_bc.T @ cam.r_bc, np.eye(3)) and np.linalg.det(cam.r_bc) > 0
    # yaw 90 deg: the optical axis points left (body +y) and 30 deg down
    assert np.allclose(yawed.r_bc[:, 2], [0.0, math.cos(math.radians(30)), -0.5], atol=1e-12)
    # roll 90 deg about the optical axis: image x becomes the old image y
    assert np.allclose(rolled.r_bc[:, 2], base.r_bc[:, 2])
    assert np.allclose(rolled.r_bc[:, 0], base.r_bc[:, 1])
    settings = CameraSettings(roll_deg=10.0, yaw_deg=-20.0)
    assert np.allclose(
        CameraModel.from_settings(settings).r_bc,
        CameraModel(roll_deg=10.0, yaw_deg=-20.0).r_bc,
    )


def test_lens_intrinsics_and_distortion_round_trip() -> None:
    from core.camera.calibration import LensCalibration

    lens = LensCalibration(
        320, 240, 250.0, 240.0, 150.0, 125.0, "radtan", (-0.3, 0.1, 0.001, 0.002, 0.0)
    )
    cam = CameraModel(lens=lens)
    assert cam.distorted and cam.k[0, 0] == 250.0 and cam.k[1, 1] == 240.0
    uv = cam.project_camera(np.array([[0.1, -0.2, 1.0]]))
    assert np.allclose(uv, [[150.0 + 25.0, 125.0 - 48.0]])
    grid = np.array([[5.0, 5.0], [160.0, 120.0], [310.0, 230.0], [20.0, 220.0]])
    assert np.allclose(cam.distort_px(cam.undistort_px(grid)), grid, atol=1e-6)
    assert np.linalg.norm(cam.undistort_px(grid)[0] - grid[0]) > 10.0  # barrel at the corner
    assert np.allclose(CameraModel().undistort_px(grid), grid)
