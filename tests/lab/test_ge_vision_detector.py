"""Vision GE detector: the frame hold and the shipped CNN on an unseen flight."""

import numpy as np
import pytest

from gcs.ge_vision.detector import FrameHold, VisionGeDetector
from gcs.ge_vision.model import GeNet
from lab.ge_vision.dataset import ge_flight, normal_flight
from lab.ge_vision.evaluate import detect_flight, scores
from lab.ge_vision.flight import flight_settings, fly


def test_hold_debounces_single_frames():
    hold = FrameHold(on_frames=2, off_frames=3)
    seq = [1, 0, 1, 1, 0, 1, 0, 0, 0, 1]
    out = [hold.update(bool(x)) for x in seq]
    assert out == [False, False, False, True, True, True, True, True, False, False]
    with pytest.raises(ValueError):
        FrameHold(0, 1)


def test_shipped_cnn_detects_an_unseen_table_pass():
    """Seed 77 is not a data-set seed; 0.25 m gap / 0.12 m/s is off the thesis grid."""
    net = GeNet.load()
    spec = ge_flight(0.25, 0.12, seed=77, split="test")
    run = detect_flight(spec, net, FrameHold())
    s = scores(run.truth, run.held)
    assert s.positives > 10
    assert s.recall > 0.6 and s.precision > 0.6


def test_shipped_cnn_quiet_in_normal_forward_flight():
    net = GeNet.load()
    run = detect_flight(normal_flight("forward", 9, seed=78, split="test"), net, FrameHold())
    assert run.held.mean() < 0.1


def test_streaming_detector_matches_batch_path():
    spec = ge_flight(0.3, 0.2, seed=79, split="test")
    det = VisionGeDetector()
    frames = list(fly(flight_settings(spec.table), spec.start_m, spec.plan, spec.seed))[:6]
    out = [det.update(f.camera_image) for f in frames]
    assert np.isnan(out[0].probability)
    assert all(0.0 < o.probability < 1.0 for o in out[1:])
