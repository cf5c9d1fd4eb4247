"""The SLAM on rendered flights with ground truth (sitl.camera.renderer frames, JPEG round trip).

The SLAM is initialised once from the true altitude and never sees an altimeter again, so its z
error is what the fault detector would see during an altimeter fault.
"""

from __future__ import annotations

import numpy as np
import pytest

from core.camera.model import CameraModel
from core.settings import SlamSettings
from core.vehicle_settings import CameraSettings
from gcs.slam import MetricMonoSlam
from lab.slam.flights import hover_descent_hold, imu_attitude, render_flight, table_pass
from lab.slam.track_flight import track_flight

CAMERA_SETTINGS = CameraSettings()
CAMERA = CameraModel.from_settings(CAMERA_SETTINGS)
SETTINGS = SlamSettings(keyframe_translation_m=0.15)


@pytest.fixture(scope="module")
def descent():
    flight = hover_descent_hold(np.random.default_rng(3), duration_s=14.0)
    return flight, list(render_flight(flight, CAMERA_SETTINGS, seed=3, jpeg_quality=70))


@pytest.fixture(scope="module")
def table():
    flight = table_pass(np.random.default_rng(1), duration_s=16.0)
    return flight, list(render_flight(flight, CAMERA_SETTINGS, seed=1, jpeg_quality=70))


def test_descent_reproduces_altitude_within_1_cm(descent):
    flight, frames = descent
    hints = imu_attitude(flight, np.random.default_rng(3))  # biased, noisy autopilot attitude
    run = track_flight(MetricMonoSlam(CAMERA, SETTINGS), flight, frames, hints)
    assert run.ok.all()
    assert flight.pos_m[-1, 2] < 0.55  # the flight really went down from 1 m
    assert np.max(np.abs(run.pos_m[:, 2] - flight.pos_m[:, 2])) < 0.01


def test_tracking_is_deterministic(descent):
    flight, frames = descent
    frames = frames[:60]
    runs = [
        track_flight(MetricMonoSlam(CAMERA, SETTINGS), flight, frames, flight.q_body_to_world)
        for _ in range(2)
    ]
    assert np.array_equal(runs[0].pos_m, runs[1].pos_m)
    assert np.array_equal(runs[0].q_body_to_world, runs[1].q_body_to_world)


def test_table_does_not_corrupt_altitude_and_is_mapped_at_its_height(table):
    flight, frames = table
    slam = MetricMonoSlam(CAMERA, SETTINGS)
    run = track_flight(slam, flight, frames, flight.q_body_to_world)
    assert run.ok.all()
    over = flight.fault  # frames with the table under the vehicle
    assert over.sum() > 30
    # A range sensor would jump by the 0.4 m table height here; the SLAM must not.
    assert np.max(np.abs(run.pos_m[over, 2] - flight.pos_m[over, 2])) < 0.025
    box = flight.world.boxes[0]
    pts = slam.map_points_m
    inside = (
        (pts[:, 0] > box.x_min_m + 0.05)
        & (pts[:, 0] < box.x_max_m - 0.05)
        & (pts[:, 1] > box.y_min_m + 0.05)
        & (pts[:, 1] < box.y_max_m - 0.05)
    )
    assert inside.sum() > 100
    assert np.median(pts[inside, 2]) == pytest.approx(box.height_m, abs=0.02)


def test_loss_on_blank_frames_is_detected_and_relocalisation_recovers(descent):
    flight, frames = descent
    slam = MetricMonoSlam(CAMERA, SETTINGS)
    assert slam.initialise(frames[0], 0.0, flight.pos_m[0, 2], flight.q_body_to_world[0])
    for i in range(1, 15):
        assert slam.track(frames[i], flight.t_s[i], flight.q_body_to_world[i]).state == "ok"
    last_good = slam.track(frames[15], flight.t_s[15], flight.q_body_to_world[15])
    blank = [np.zeros_like(frames[0]), np.full_like(frames[0], 128)]
    for i in range(16, 24):
        pose = slam.track(blank[i % 2], flight.t_s[i], flight.q_body_to_world[i])
        assert pose.state == "lost" and not pose.ok and pose.n_inliers == 0
        assert np.array_equal(pose.pos_m, last_good.pos_m)  # holds the last good pose
    back = slam.track(frames[24], flight.t_s[24], flight.q_body_to_world[24])
    assert back.state == "relocalised" and back.ok
    assert np.linalg.norm(back.pos_m - flight.pos_m[24]) < 0.01
    after = slam.track(frames[25], flight.t_s[25], flight.q_body_to_world[25])
    assert after.state == "ok"
