"""FoE: RANSAC least-squares intersection on synthetic tracks and on rendered frames."""

import math

import numpy as np

from gcs.ge_vision.foe import FoeTracker, fit_foe
from gcs.ge_vision.table_cases import Table
from lab.ge_vision.flight import CAMERA_PITCH_DEG, Segment, flight_settings, fly


def test_recovers_a_known_foe_among_outliers():
    rng = np.random.default_rng(3)
    foe = np.array([70.0, 25.0])
    p0 = rng.uniform(0, 160, size=(80, 2))
    p1 = p0 + 0.05 * (p0 - foe) + rng.normal(0, 0.05, size=p0.shape)
    p1[:20] = p0[:20] + rng.normal(0, 3.0, size=(20, 2))  # 25 % outliers
    est = fit_foe(np.hstack([p0, p1]), np.random.default_rng(0))
    assert est is not None
    assert abs(est.u_px - foe[0]) < 1.0 and abs(est.v_px - foe[1]) < 1.0
    assert est.inliers >= 55


def test_too_few_moving_tracks_gives_none():
    p = np.random.default_rng(0).uniform(0, 100, size=(10, 2))
    assert fit_foe(np.hstack([p, p + 0.01]), np.random.default_rng(0)) is None


def test_forward_flight_foe_is_the_heading_pixel():
    """Level forward flight: the FoE is the image of the horizontal heading,
    v = cy - f tan(-pitch), for the 160x120, 70 deg camera."""
    s = flight_settings(Table())
    tracker = FoeTracker(np.random.default_rng(0))
    v = []
    plan = [Segment(0.3, (0.0, 0.0, 0.0)), Segment(2.5, (0.15, 0.0, 0.0))]
    for frame in fly(s, (-1.5, 0.0, 0.7), plan, seed=2):
        foe = tracker.update(frame.camera_image)
        if foe is not None and frame.t_s > 1.3:
            v.append(foe.v_px)
    f = 80.0 / math.tan(math.radians(35.0))
    expected = 59.5 - f * math.tan(math.radians(-CAMERA_PITCH_DEG))
    assert len(v) > 15
    assert abs(float(np.median(v)) - expected) < 6.0
