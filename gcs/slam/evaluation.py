"""Trajectory error metrics in the style of evo (Grupp 2017): ATE and RPE of positions.

The SLAM is metric and in the world frame, so the absolute trajectory error is reported both
raw (no alignment) and after a rigid SE(3) alignment (Umeyama, no scale), as ``evo_ape`` does.
Positions in metres; quaternions ``[w, x, y, z]`` body to world.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gcs.slam.flights import Flight
from gcs.slam.slam import MetricMonoSlam
from plugins.base import FloatArray
from sitl.camera.model import quat_to_rotation


def rigid_alignment(est_m: FloatArray, ref_m: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(R, t) minimising sum |R est + t - ref|^2 over (N, 3) point pairs (Umeyama, no scale)."""
    mu_e, mu_r = est_m.mean(axis=0), ref_m.mean(axis=0)
    cov = (ref_m - mu_r).T @ (est_m - mu_e) / len(est_m)
    u, _, vt = np.linalg.svd(cov)
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    r = u @ d @ vt
    return r, mu_r - r @ mu_e


def ate_rmse(est_m: FloatArray, ref_m: FloatArray, align: bool) -> float:
    """Root-mean-square position error [m], optionally after a rigid alignment."""
    if align:
        r, t = rigid_alignment(est_m, ref_m)
        est_m = est_m @ r.T + t
    return float(np.sqrt(np.mean(np.sum((est_m - ref_m) ** 2, axis=1))))


def rpe_rmse(
    t_s: FloatArray,
    est_m: FloatArray,
    est_q: FloatArray,
    ref_m: FloatArray,
    ref_q: FloatArray,
    delta_s: float,
) -> float:
    """RMS translation of the relative pose error over ``delta_s`` [m] (evo_rpe, unit = seconds).

    For each pair (i, j = i + delta): E = (Ref_i^-1 Ref_j)^-1 (Est_i^-1 Est_j), error |t(E)|.
    """
    j = np.searchsorted(t_s, t_s + delta_s - 1e-9)  # first sample at or after t + delta
    i = np.flatnonzero(j < len(t_s))
    if len(i) == 0:
        return float("nan")
    errs = []
    for a, b in zip(i, j[i], strict=True):
        ra, rb = quat_to_rotation(ref_q[a]), quat_to_rotation(ref_q[b])
        ea = quat_to_rotation(est_q[a])
        d_ref_r, d_ref_t = ra.T @ rb, ra.T @ (ref_m[b] - ref_m[a])
        d_est_t = ea.T @ (est_m[b] - est_m[a])
        errs.append(np.linalg.norm(d_ref_r.T @ (d_est_t - d_ref_t)))
    return float(np.sqrt(np.mean(np.square(errs))))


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
