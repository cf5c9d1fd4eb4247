"""Tracking at a pyramid level (``slam.track_width_px``): a VGA camera's frames are halved with
cv2.pyrDown and tracked with the camera halved alike (issue 23)."""

from __future__ import annotations

import numpy as np
import pytest

from core.camera.calibration import LensCalibration
from core.camera.model import CameraModel
from core.settings import SlamSettings
from core.vehicle_settings import CameraSettings
from gcs.slam.slam import MetricMonoSlam
from lab.slam.flights import hover_descent_hold, render_flight
from lab.slam.track_flight import track_flight


def test_a_pinhole_halved_is_the_pinhole_of_the_half_size() -> None:
    vga = CameraModel(width_px=640, height_px=480)
    half = vga.pyramid_level(1)
    assert (half.width_px, half.height_px) == (320, 240)
    np.testing.assert_allclose(half.k, CameraModel(width_px=320, height_px=240).k)
    assert vga.pyramid_level(0) == vga
    odd = CameraModel(width_px=641, height_px=481).pyramid_level(1)
    assert (odd.width_px, odd.height_px) == (321, 241)  # cv2.pyrDown's (w + 1) // 2
    with pytest.raises(ValueError, match="pyramid level"):
        vga.pyramid_level(-1)


def test_a_lens_keeps_its_distortion_and_scales_its_intrinsics() -> None:
    lens = LensCalibration(640, 480, 500.0, 502.0, 321.0, 239.0, "radtan", (-0.2, 0.05, 0, 0, 0))
    cam = CameraModel(width_px=640, height_px=480, lens=lens).pyramid_level(2)
    assert cam.lens is not None and cam.lens.coefficients == lens.coefficients
    np.testing.assert_allclose(cam.k[0], [125.0, 0.0, (321.0 + 0.5) / 4 - 0.5])
    np.testing.assert_allclose(cam.k[1], [0.0, 125.5, (239.0 + 0.5) / 4 - 0.5])


def test_vga_frames_tracked_at_level_1_stay_metric() -> None:
    camera = CameraSettings(width_px=640, height_px=480, rate_hz=15.0)
    flight = hover_descent_hold(np.random.default_rng(0), duration_s=6.0)
    frames = list(render_flight(flight, camera, 0, jpeg_quality=70))
    slam = MetricMonoSlam(CameraModel.from_settings(camera), SlamSettings(track_width_px=320))
    assert slam.level == 1 and slam.camera.width_px == 320
    run = track_flight(slam, flight, frames, flight.q_body_to_world)
    assert run.ok.all()
    truth = flight.pos_m - flight.pos_m[0] * [1.0, 1.0, 0.0]
    assert np.abs(run.pos_m[:, 2] - truth[:, 2]).max() < 0.01  # descending from 1 m
    assert slam.keypoints_px[:, 0].max() > 320  # shown in the VGA frame's pixels
    with pytest.raises(Exception, match="frames are"):
        slam.track(frames[0][:100, :100], 10.0, flight.q_body_to_world[0])
