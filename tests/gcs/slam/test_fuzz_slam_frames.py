"""Degenerate frames through the SLAM's tracking and map update (what the vision step calls):
blank, repeated, a single feature, every feature on one line, or a real view cut to a strip,
in any order between real views of a slow flight. Nothing may raise; a pose said to be
tracked is finite and has at least ``min_inliers`` inliers; a frame without texture is lost."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.camera.model import CameraModel
from core.settings import SlamSettings
from core.vehicle_settings import CameraSettings, WorldSettings
from gcs.slam import MetricMonoSlam
from sitl.camera.renderer import Renderer

CAMERA_SETTINGS = CameraSettings()
CAMERA = CameraModel.from_settings(CAMERA_SETTINGS)
LEVEL = np.array([1.0, 0.0, 0.0, 0.0])
H, W = CAMERA.height_px, CAMERA.width_px
DT_S = 1.0 / 30.0
KINDS = ("real", "blank", "repeat", "one", "line", "strip", "noise")


@pytest.fixture(scope="module")
def renderer() -> Renderer:
    return Renderer(CAMERA_SETTINGS, WorldSettings(), seed=7)


def _gray(image: np.ndarray) -> np.ndarray:
    return image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)


def _frame(kind: str, real: np.ndarray, last: np.ndarray, value: int) -> np.ndarray:
    """A frame of ``kind``; ``real`` the true view now, ``last`` the previous frame."""
    if kind == "real":
        return real
    if kind == "repeat":
        return last
    if kind == "noise":
        return np.random.default_rng(value).integers(0, 256, (H, W), dtype=np.uint8)
    frame = np.full((H, W), value % 256, dtype=np.uint8)
    if kind == "one":
        frame[100:108, 150:158] = 255 - value % 256
    elif kind == "line":  # corners along one image row: a degenerate (collinear) geometry
        for u in range(10, W - 10, 12):
            frame[118:124, u : u + 6] = 255 - value % 256
    elif kind == "strip":  # the real view but a 6 px band of it
        frame[117:123] = real[117:123]
    return frame


@settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(
    kinds=st.lists(st.sampled_from(KINDS), min_size=1, max_size=24),
    value=st.integers(0, 255),
    speed_m_s=st.floats(0.0, 0.6),
)
def test_degenerate_frames_never_raise(
    renderer: Renderer, kinds: list[str], value: int, speed_m_s: float
) -> None:
    settings_ = SlamSettings()
    slam = MetricMonoSlam(CAMERA, settings_)
    first = _gray(renderer.render([0.0, 0.0, 1.0], LEVEL))
    assert slam.initialise(first, 0.0, 1.0, LEVEL)
    last = first
    for i, kind in enumerate(kinds, start=1):
        t_s = i * DT_S
        real = _gray(renderer.render([speed_m_s * t_s, 0.0, 1.0], LEVEL))
        frame = _frame(kind, real, last, value + i)
        pose = slam.track(frame, t_s, LEVEL)
        slam.update_map()
        if pose.ok:
            assert np.all(np.isfinite(pose.pos_m)) and np.all(np.isfinite(pose.q_body_to_world))
            assert pose.n_inliers >= settings_.min_inliers
        if kind == "blank":
            assert not pose.ok
        last = frame
    assert np.all(np.isfinite(slam.map_points_m))


def test_keyframes_from_a_hovering_camera_repeating_one_frame(renderer: Renderer) -> None:
    """The same frame over and over (a frozen camera driver): zero parallax for every new
    keyframe's triangulation, nothing to refine; the pose stays where it was."""
    slam = MetricMonoSlam(CAMERA, SlamSettings())
    frame = _gray(renderer.render([0.0, 0.0, 1.0], LEVEL))
    assert slam.initialise(frame, 0.0, 1.0, LEVEL)
    for i in range(1, 120):
        pose = slam.track(frame, i * DT_S, LEVEL)
        slam.update_map()
        assert pose.ok
        assert np.linalg.norm(pose.pos_m - [0.0, 0.0, 1.0]) < 0.01
