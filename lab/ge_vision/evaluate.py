"""Scores of the vision GE detector and the FoE signal on unseen flights (thesis 5.3.3-5.3.4)."""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

import numpy as np

from gcs.ge_vision.detector import FrameHold
from gcs.ge_vision.flow_input import dense_flow
from gcs.ge_vision.foe import FoeTracker
from gcs.ge_vision.model import GeNet
from lab.ge_vision.dataset import FlightSpec, flight_flows
from lab.ge_vision.flight import flight_settings, fly


@dataclass(frozen=True, slots=True)
class Scores:
    """Binary scores; ``n`` samples, ``positives`` true GE samples."""

    accuracy: float
    precision: float
    recall: float
    false_positives: int
    n: int
    positives: int


def scores(truth: np.ndarray, pred: np.ndarray) -> Scores:
    t, p = np.asarray(truth, bool), np.asarray(pred, bool)
    tp, fp = int((t & p).sum()), int((~t & p).sum())
    fn = int((t & ~p).sum())
    return Scores(
        accuracy=float((t == p).mean()) if len(t) else float("nan"),
        precision=tp / (tp + fp) if tp + fp else float("nan"),
        recall=tp / (tp + fn) if tp + fn else float("nan"),
        false_positives=fp,
        n=len(t),
        positives=int(t.sum()),
    )


@dataclass(frozen=True, slots=True)
class FlightDetections:
    """Per-frame truth, CNN probability, raw and held decisions of one flight."""

    name: str
    truth: np.ndarray
    probability: np.ndarray
    raw: np.ndarray
    held: np.ndarray


CLIMB_VETO_M_S = 0.05
"""A GE flag is vetoed while the vehicle is commanded to climb faster than this [m/s]: the
ground station knows its own command, and a commanded climb looks like a GE push in the flow
(the false positives the thesis expected in upward moves, 5.3.3)."""


def detect_flight(
    spec: FlightSpec, net: GeNet, hold: FrameHold, threshold: float = 0.5, veto: bool = False
) -> FlightDetections:
    """Run the CNN over every flow of a flight in order, with the hold; with ``veto`` a frame
    commanded to climb faster than CLIMB_VETO_M_S counts as negative."""
    hold.reset()
    truth, prob, raw, held = [], [], [], []
    for flow, frame in flight_flows(spec):
        p = float(net.probability(flow))
        positive = p > threshold and not (veto and frame.vz_cmd_m_s > CLIMB_VETO_M_S)
        truth.append(frame.ge)
        prob.append(p)
        raw.append(positive)
        held.append(hold.update(positive))
    return FlightDetections(spec.name, *(np.array(a) for a in (truth, prob, raw, held)))


@dataclass(frozen=True, slots=True)
class FoeTrend:
    """Linear trends [px/s] and medians [px] of the FoE's vertical coordinate (image v, down)
    over the forward flight before the GE episode and during it."""

    normal_slope_px_s: float
    ge_slope_px_s: float
    normal_median_px: float
    ge_median_px: float
    normal_n: int
    ge_n: int


def foe_trend(spec: FlightSpec, seed: int, forward_from_s: float = 1.0) -> FoeTrend:
    """FoE v over a GE flight: the normal part is forward flight (from ``forward_from_s``)
    before the first GE frame, the GE part the GE-labelled frames."""
    tracker = FoeTracker(np.random.default_rng(seed))
    t_n, v_n, t_g, v_g = [], [], [], []
    seen_ge = False
    for frame in fly(flight_settings(spec.table), spec.start_m, spec.plan, spec.seed):
        foe = tracker.update(frame.camera_image)
        seen_ge |= frame.ge
        if foe is None:
            continue
        if frame.ge:
            t_g.append(frame.t_s)
            v_g.append(foe.v_px)
        elif not seen_ge and frame.t_s >= forward_from_s:
            t_n.append(frame.t_s)
            v_n.append(foe.v_px)

    def slope(t: list[float], v: list[float]) -> float:
        return float(np.polyfit(t, v, 1)[0]) if len(t) >= 3 else float("nan")

    return FoeTrend(
        slope(t_n, v_n), slope(t_g, v_g), float(np.median(v_n)) if v_n else float("nan"),
        float(np.median(v_g)) if v_g else float("nan"), len(v_n), len(v_g),
    )  # fmt: skip


@dataclass(frozen=True, slots=True)
class FrameTiming:
    """Mean wall time per frame [ms] of the dense flow, the CNN and the FoE fit."""

    flow_ms: float
    cnn_ms: float
    foe_ms: float


def time_per_frame(frames: list[np.ndarray], camera: list[np.ndarray], net: GeNet) -> FrameTiming:
    """Time the per-frame pipeline over consecutive 100x100 ``frames`` and their full-size
    ``camera`` images."""
    flows = []
    t0 = time.perf_counter()
    for a, b in itertools.pairwise(frames):
        flows.append(dense_flow(a, b))
    t1 = time.perf_counter()
    for f in flows:
        net.probability(f)
    t2 = time.perf_counter()
    tracker = FoeTracker(np.random.default_rng(0))
    for img in camera:
        tracker.update(img)
    t3 = time.perf_counter()
    n = len(flows)
    return FrameTiming(1e3 * (t1 - t0) / n, 1e3 * (t2 - t1) / n, 1e3 * (t3 - t2) / len(camera))
