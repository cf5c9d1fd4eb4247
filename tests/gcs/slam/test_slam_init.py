"""Initialisation by ray-ground intersection (thesis eq. 2.8) from one faultless altitude."""

from __future__ import annotations

import numpy as np
import pytest

from core.camera.model import CameraModel
from core.settings import SlamSettings
from core.vehicle_settings import CameraSettings, WorldSettings
from gcs.slam import MetricMonoSlam
from sitl.camera.renderer import Renderer
from sitl.state import euler_to_quat

CAMERA_SETTINGS = CameraSettings()
CAMERA = CameraModel.from_settings(CAMERA_SETTINGS)
LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def renderer():
    return Renderer(CAMERA_SETTINGS, WorldSettings(), seed=7)


def test_initial_map_lies_on_the_floor_under_the_keypoints(renderer):
    q = euler_to_quat(np.array([0.03]), np.array([-0.02]), np.array([0.5]))[0]
    slam = MetricMonoSlam(CAMERA, SlamSettings())
    assert slam.initialise(renderer.render([0.0, 0.0, 1.0], q), 0.0, 1.0, q)
    pts = slam.map_points_m
    assert len(pts) > 300
    assert np.max(np.abs(pts[:, 2])) < 1e-9
    # Every map point projects back onto its keypoint from the true pose (x, y = 0 at init).
    extr = CAMERA.world_to_camera([0.0, 0.0, 1.0], q)
    kf = slam.map.keyframes[0]
    have = kf.point_ids >= 0
    uv, _ = CAMERA.project(slam.map.points_m[kf.point_ids[have]], extr)
    assert np.max(np.abs(uv - kf.features.uv_px[have])) < 1e-6


@pytest.mark.parametrize("claimed_m", [1.0, 1.2])
def test_scale_comes_from_the_initial_altitude(renderer, claimed_m):
    """Truth 1 m. Moving to 0.9 m is reported as 0.9 m when initialised with the right altitude,
    and scaled by the claimed/true ratio when not: the metric scale is the altitude's."""
    slam = MetricMonoSlam(CAMERA, SlamSettings())
    assert slam.initialise(renderer.render([0.0, 0.0, 1.0], LEVEL), 0.0, claimed_m, LEVEL)
    target = np.array([0.04, -0.03, 0.9])
    start = np.array([0.0, 0.0, 1.0])
    for k, s in enumerate(np.linspace(0.0, 1.0, 8)[1:], start=1):
        pose = slam.track(renderer.render(start + s * (target - start), LEVEL), k / 15)
    assert pose.ok
    assert pose.pos_m == pytest.approx(target * claimed_m, abs=4e-3)


def test_bad_inputs_give_clear_errors(renderer):
    slam = MetricMonoSlam(CAMERA, SlamSettings())
    with pytest.raises(RuntimeError, match="before a successful initialise"):
        slam.track(renderer.render([0.0, 0.0, 1.0], LEVEL), 0.0)
    assert not slam.initialise(np.zeros((240, 320), np.uint8), 0.0, 1.0, LEVEL)
    assert not slam.initialised
    image = renderer.render([0.0, 0.0, 1.0], LEVEL)
    for altitude in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="altitude"):
            slam.initialise(image, 0.0, altitude, LEVEL)
    with pytest.raises(ValueError, match="uint8"):
        slam.initialise(image.astype(np.float32), 0.0, 1.0, LEVEL)
