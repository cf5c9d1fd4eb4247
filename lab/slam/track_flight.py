"""Offline SLAM runs on rendered flights (:mod:`lab.slam.flights`): what the SLAM reports for
each frame, scored with :mod:`gcs.slam.evaluation`."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gcs.slam.slam import MetricMonoSlam
from lab.slam.flights import Flight
from plugins.base import FloatArray


@dataclass(frozen=True, slots=True)
class TrackedFlight:
    """What the SLAM reported for each frame of a flight (frame 0 = initialisation).

    pos_m (N, 3), q_body_to_world (N, 4), ok (N,), state (N,) str, frame_s (N,) wall time per
    frame [s] (initialise for frame 0, track after).
    """

    pos_m: FloatArray
    q_body_to_world: FloatArray
    ok: np.ndarray
    state: np.ndarray
    frame_s: FloatArray


def track_flight(
    slam: MetricMonoSlam,
    flight: Flight,
    frames: Sequence[np.ndarray],
    attitude_hints: FloatArray | None,
) -> TrackedFlight:
    """Initialise ``slam`` on frame 0 with the true altitude and the frame-0 attitude (the hint's
    if given, as the GCS would), then track the rest with the (N, 4) ``attitude_hints``."""
    n = len(frames)
    pos, q = np.zeros((n, 3)), np.zeros((n, 4))
    ok, state, frame_s = np.zeros(n, dtype=bool), np.empty(n, dtype=object), np.zeros(n)
    start = time.perf_counter()
    q0 = flight.q_body_to_world[0] if attitude_hints is None else attitude_hints[0]
    if not slam.initialise(frames[0], flight.t_s[0], flight.pos_m[0, 2], q0):
        raise RuntimeError(f"{flight.name}: SLAM initialisation failed on frame 0")
    frame_s[0] = time.perf_counter() - start
    pos[0], q[0], ok[0], state[0] = [0.0, 0.0, flight.pos_m[0, 2]], q0, True, "ok"
    for i in range(1, n):
        hint = None if attitude_hints is None else attitude_hints[i]
        start = time.perf_counter()
        p = slam.track(frames[i], flight.t_s[i], hint)
        frame_s[i] = time.perf_counter() - start
        pos[i], q[i], ok[i], state[i] = p.pos_m, p.q_body_to_world, p.ok, p.state
    return TrackedFlight(pos, q, ok, state, frame_s)
