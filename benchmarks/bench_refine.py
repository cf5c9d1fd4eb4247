"""SLAM local bundle adjustment: the Schur-complement Levenberg-Marquardt (gcs.slam.refine)
against scipy's sparse trust-region solver (least_squares, TRF + lsmr, Huber, the same 8
evaluations; the product's solver before it) on the same window problems.

The problems are captured at every keyframe of rendered flights (lab.slam.flights, JPEG 70 as on
the link) while the SLAM flies them with its own refine; each is then solved by both solvers,
alternating which goes first. Prints per flight the median and p95 solve time [ms], the speed-up
(scipy time / Schur time, per problem, median) and the Huber cost each reaches relative to the
cost before adjusting (lower is better).

Usage: python benchmarks/bench_refine.py [--flights hover-descent-hold table-pass] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import time

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import csr_matrix

from core.camera.model import CameraModel
from core.settings import SlamSettings
from core.vehicle_settings import CameraSettings
from gcs.slam import slam as slam_module
from gcs.slam.refine import (
    HUBER_SIGMAS,
    MAX_ITERATIONS,
    WindowProblem,
    WindowState,
    huber_cost,
    solve_schur_lm,
    window_problem,
)
from gcs.slam.slam import MetricMonoSlam
from lab.slam.flights import hover_descent_hold, imu_attitude, render_flight, table_pass


def solve_scipy(problem: WindowProblem, state: WindowState) -> WindowState:
    """The former solver: TRF with lsmr on the sparse Jacobian, Huber loss, x_scale 'jac'."""
    n_kf, n_pt = len(problem.free_kf), len(problem.free_pt)
    n_obs = len(problem.obs_kf)

    def moved(x: np.ndarray) -> WindowState:
        return problem.retract(state, x[: 6 * n_kf].reshape(n_kf, 6), x[6 * n_kf :].reshape(-1, 3))

    rows = np.repeat(np.arange(2 * n_obs), 9).reshape(n_obs, 2, 9)
    cols = np.zeros((n_obs, 2, 9), dtype=np.int64)
    cols[:, :, :6] = (6 * np.maximum(problem.obs_kf_slot, 0)[:, None] + np.arange(6))[:, None]
    point_cols = 6 * n_kf + 3 * np.maximum(problem.obs_pt_slot, 0)[:, None] + np.arange(3)
    cols[:, :, 6:] = point_cols[:, None]
    mask = np.zeros((n_obs, 2, 9), dtype=bool)
    mask[problem.obs_kf_slot >= 0, :, :6] = True
    mask[problem.obs_pt_slot >= 0, :, 6:] = True

    def jacobian(x: np.ndarray) -> csr_matrix:
        _, j_pose, j_point = problem.linearise(moved(x))
        vals = np.concatenate([j_pose, j_point], axis=2)
        return csr_matrix(
            (vals[mask], (rows[mask], cols[mask])), shape=(2 * n_obs, 6 * n_kf + 3 * n_pt)
        )

    sol = least_squares(
        lambda x: problem.residuals(moved(x)).ravel(),
        np.zeros(6 * n_kf + 3 * n_pt),
        jac=jacobian,
        loss="huber",
        f_scale=HUBER_SIGMAS,
        max_nfev=MAX_ITERATIONS,
        x_scale="jac",
        method="trf",
        tr_solver="lsmr",
    )
    return moved(sol.x)


def capture(flight_name: str, seed: int) -> list[tuple[WindowProblem, WindowState]]:
    """Every window problem the SLAM solves while it tracks the flight."""
    makers = {"hover-descent-hold": hover_descent_hold, "table-pass": table_pass}
    flight = makers[flight_name](np.random.default_rng(seed))
    camera_settings = CameraSettings()
    camera = CameraModel.from_settings(camera_settings)
    frames = list(render_flight(flight, camera_settings, seed, 70))
    hints = imu_attitude(flight, np.random.default_rng(seed + 1000))
    slam = MetricMonoSlam(camera, SlamSettings())
    if not slam.initialise(frames[0], flight.t_s[0], flight.pos_m[0, 2], hints[0]):
        raise RuntimeError(f"{flight_name}: SLAM initialisation failed")
    problems = []
    refine = slam_module.refine_window

    def recording_refine(camera: CameraModel, slam_map, window: int) -> float:
        built = window_problem(camera, slam_map, window)
        if built is not None:
            problem, state = built
            problems.append((problem, WindowState(state.r_cw, state.t_cw, state.points_m.copy())))
        return refine(camera, slam_map, window)

    slam_module.refine_window = recording_refine
    try:
        for i in range(1, len(frames)):
            slam.track(frames[i], flight.t_s[i], hints[i])
    finally:
        slam_module.refine_window = refine
    return problems


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", nargs="+", default=["hover-descent-hold", "table-pass"])
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    cv2.setNumThreads(1)
    print(f"load average {os.getloadavg()[0]:.1f}")
    print(
        f"{'flight':<19}{'problems':>9}{'obs med':>8}{'scipy ms':>9}{'p95':>6}{'schur ms':>9}"
        f"{'p95':>6}{'speed-up':>9}{'cost scipy':>11}{'cost schur':>11}"
    )
    for name in a.flights:
        problems = capture(name, a.seed)
        times = np.zeros((len(problems), 2))
        costs = np.zeros((len(problems), 2))
        for i, (problem, state) in enumerate(problems):
            start = huber_cost(problem.residuals(state))
            solvers = [lambda p=problem, s=state: solve_scipy(p, s),
                       lambda p=problem, s=state: solve_schur_lm(p, s)[0]]  # fmt: skip
            for j in ((0, 1), (1, 0))[i % 2]:
                t0 = time.perf_counter()
                solved = solvers[j]()
                times[i, j] = time.perf_counter() - t0
                costs[i, j] = huber_cost(problem.residuals(solved)) / start
        n_obs = np.median([len(p.obs_kf) for p, _ in problems])
        ms = 1e3 * times
        print(
            f"{name:<19}{len(problems):>9}{n_obs:>8.0f}{np.median(ms[:, 0]):>9.1f}"
            f"{np.percentile(ms[:, 0], 95):>6.1f}{np.median(ms[:, 1]):>9.1f}"
            f"{np.percentile(ms[:, 1], 95):>6.1f}{np.median(times[:, 0] / times[:, 1]):>8.1f}x"
            f"{np.median(costs[:, 0]):>11.3f}{np.median(costs[:, 1]):>11.3f}"
        )


if __name__ == "__main__":
    main()
