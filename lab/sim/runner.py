"""The in-process lock-step runner: reduced z-axis (or 6-DOF) vehicle + thesis sampling +
outer loop.

One tick per inner-loop period at time t: vision observes z(t); the altimeter samples
(inner reading, maybe a publication); before ``outer_start_s`` the autopilot's take-off sets
the velocity command; at the outer-loop instants (see ``Scenario``) the detector and, once
active, the outer law run on the latest published y_r, the latest vision sample and y_i(t);
then the inner PI acts on the reading and the physics integrates to t + inner_period_s. The
flight log has one row per outer-loop instant. No network, no wall clock. The 6-DOF vehicle
(:mod:`lab.sim.rigid_twin`) samples its altimeter inside its own inner tick, so there the
readings the outer loop sees at t are from t - inner_period_s at the latest.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from core.vehicle_settings import AltimeterSettings
from core.vertical_pi import VerticalVelocityPI
from gcs.record.run_metrics import RunMetrics, score
from gcs.scenarios import Scenario, detector_choice, make_controller, make_detector
from lab.sim.rigid_twin import RigidBodyTwin, twin_settings
from lab.sim.vision import VisionAltitude
from plugins.base import AltitudeMeasurements, Detector, OuterLoop, Reference
from plugins.faults import ALTIMETER_FAULTS
from plugins.ground_effect import GROUND_EFFECTS
from sitl.altimeter import Altimeter
from sitl.reduced_z import ReducedZVehicle

LOG_COLUMNS = (
    "t", "z_ref", "vz_cmd", "thrust_cmd", "alt", "vz", "z_vision",
    "truth_z", "truth_vz", "delta_true", "fault_flag", "j",
)  # fmt: skip
"""Flight log contract columns (design.md) plus delta_true, fault_flag and the detector's J."""


@dataclass
class RunResult:
    """Outer-loop-rate series (``LOG_COLUMNS``; alt = the published y_r the outer loop saw),
    the altimeter's per-sample truth (inner rate) and the run's metrics."""

    scenario: str
    controller: str
    detector: str
    seed: int
    series: dict[str, np.ndarray]
    altimeter_truth: dict[str, np.ndarray]
    metrics: RunMetrics

    def flight_log(self) -> pd.DataFrame:
        return pd.DataFrame({c: self.series[c] for c in LOG_COLUMNS})

    def write_flight_log(self, path: str | Path) -> Path:
        """Write the flight log as CSV, or Parquet when ``path`` ends in .parquet."""
        path = Path(path)
        df = self.flight_log()
        if path.suffix == ".parquet":
            df.to_parquet(path, index=False)
        else:
            df.to_csv(path, index=False)
        return path


def build_vehicle(spec: Scenario, rng: np.random.Generator) -> ReducedZVehicle | RigidBodyTwin:
    """The vehicle of ``spec`` with its altimeter, fault and inner loop: the reduced z-axis
    model, or the 6-DOF SITL vehicle (``spec.airframe.dynamics`` = "rigid_body")."""
    airframe = spec.airframe
    if airframe.dynamics == "rigid_body":
        return RigidBodyTwin(twin_settings(spec), rng)
    ge = GROUND_EFFECTS.create(
        spec.ground_effect, geometry=airframe.geometry, **spec.ground_effect_params
    )
    fault = ALTIMETER_FAULTS.create(spec.fault, **spec.fault_params)
    altimeter = Altimeter(
        AltimeterSettings(period_s=spec.altimeter_period_s, noise_m=spec.altimeter_noise_m),
        fault,
        airframe.rotor_radius_m,
        rng,
    )
    g = airframe.gravity_m_s2
    lo, hi = (-math.inf, math.inf)
    if spec.thrust_limited:
        lo, hi = -g, (airframe.thrust_to_weight - 1.0) * g
    cap = spec.inner_accel_limit_m_s2
    inner = VerticalVelocityPI(
        spec.kp2, spec.ki2, spec.inner_max_vz_m_s, max(lo, -cap), min(hi, cap),
        anti_windup=spec.inner_anti_windup,
    )  # fmt: skip
    return ReducedZVehicle(
        altimeter=altimeter,
        inner=inner,
        ground_effect=ge,
        z0_m=0.0 if spec.takeoff_vz_m_s > 0.0 else spec.start_altitude_m,
        mass_kg=airframe.mass_kg,
        gravity_m_s2=g,
        max_thrust_n=airframe.max_thrust_n,
        inner_period_s=spec.inner_period_s,
        physics_dt_s=spec.physics_dt_s,
        vref_filter_s=spec.vref_filter_s,
        actuator_lag_s=spec.actuator_lag_s,
        drag_n_s_m=spec.drag_n_s_m,
        trimmed=spec.trimmed_start,
    )


TAKEOFF_GAIN_1_S = 1.0
"""Proportional gain [1/s] of the autopilot's take-off climb on its own altimeter."""


def takeoff_command(spec: Scenario, y_r_m: float) -> float:
    """The autopilot's take-off: climb towards ``start_altitude_m`` on the reading y_r, at up
    to ``takeoff_vz_m_s`` [m/s]; 0 (hold) for a scenario that starts airborne."""
    if spec.takeoff_vz_m_s == 0.0:
        return 0.0
    u = TAKEOFF_GAIN_1_S * (spec.start_altitude_m - y_r_m)
    return max(-spec.takeoff_vz_m_s, min(spec.takeoff_vz_m_s, u))


def run_scenario(
    spec: Scenario,
    controller: OuterLoop | str,
    detector: Detector | None = None,
    seed: int = 0,
) -> RunResult:
    """Run ``spec`` once. ``controller`` is an instance or a row key of ``spec.controllers``;
    ``detector`` defaults to ``spec.detector``. Same seed, same arrays: the fault, altimeter
    noise, vision noise and jitter and y_i noise draw from child streams of
    ``np.random.default_rng(seed)``, so every controller meets the same random draws (the
    faults themselves differ where they depend on the flown height)."""
    name = controller if isinstance(controller, str) else type(controller).__name__
    key = controller if isinstance(controller, str) else None
    ctrl = make_controller(spec, controller) if isinstance(controller, str) else controller
    det = make_detector(spec, key) if detector is None else detector
    ctrl.reset()
    det.reset()
    vehicle_rng, vision_rng, inertial_rng = np.random.default_rng(seed).spawn(3)
    vehicle = build_vehicle(spec, vehicle_rng)
    vision = VisionAltitude(
        spec.vision_period_s, spec.vision_delay_s, spec.vision_noise_m, vision_rng,
        jitter_s=spec.vision_jitter_s,
    )  # fmt: skip
    n_ticks = round(spec.duration_s / spec.inner_period_s)
    rows: dict[str, list[float]] = {c: [] for c in LOG_COLUMNS}
    n_outer = 0
    t_v_used: float | None = None
    vz_cmd = 0.0
    y_i_held, t_i_next = 0.0, 0.0
    in_flight: deque[tuple[float, float]] = deque()  # (time to apply, command) when delayed
    applied = 0.0
    for _ in range(n_ticks):
        t = vehicle.t_s
        if spec.inertial_period_s > 0.0 and t >= t_i_next - 1e-9:
            y_i_held, t_i_next = vehicle.vz_m_s, t_i_next + spec.inertial_period_s
        ref = Reference(z_m=spec.reference_at(t))
        vision.observe(t, vehicle.z_m)
        y_r = vehicle.sense()
        active = t >= spec.outer_start_s - 1e-9
        if not active:
            vz_cmd = takeoff_command(spec, y_r)
        if t >= n_outer * spec.outer_period_s - 1e-9:
            n_outer += 1
            seen = vision.latest(t)
            published = vehicle.altimeter.published
            if seen is not None and published is not None:
                y_i = y_i_held if spec.inertial_period_s > 0.0 else vehicle.vz_m_s
                if spec.inertial_noise_m_s > 0.0:
                    y_i += float(inertial_rng.normal(0.0, spec.inertial_noise_m_s))
                meas = AltitudeMeasurements(
                    t_s=t, y_r_m=published[1], y_i_m_s=y_i, y_v_m=seen[1],
                    t_r_s=published[0], t_v_s=seen[0],
                )  # fmt: skip
                detection = det.update(meas)
                if active and not (spec.outer_on_new_vision and seen[0] == t_v_used):
                    vz_cmd = ctrl.update(meas, ref, detection)
                    t_v_used = seen[0]
                for col, value in (
                    ("t", t), ("z_ref", ref.z_m), ("vz_cmd", vz_cmd),
                    ("thrust_cmd", vehicle.thrust_cmd), ("alt", published[1]), ("vz", y_i),
                    ("z_vision", seen[1]), ("truth_z", vehicle.z_m), ("truth_vz", vehicle.vz_m_s),
                    ("delta_true", vehicle.altimeter.truth.delta_m[-1]),
                    ("fault_flag", float(detection.fault)), ("j", detection.j),
                ):  # fmt: skip
                    rows[col].append(value)
        if spec.command_delay_s > 0.0:
            if not in_flight or in_flight[-1][1] != vz_cmd:
                in_flight.append((t + spec.command_delay_s, vz_cmd))
            while in_flight and in_flight[0][0] <= t + 1e-9:
                applied = in_flight.popleft()[1]
            vehicle.act(applied)
        else:
            vehicle.act(vz_cmd)
    series = {c: np.asarray(v, dtype=np.float64) for c, v in rows.items()}
    metrics = score(
        series["t"],
        series["z_ref"] - series["truth_z"],
        series["fault_flag"] > 0.5,
        series["delta_true"],
        spec.rmse_from_s,
        spec.truth_threshold_m,
    )
    return RunResult(
        scenario=spec.name,
        controller=name,
        detector=detector_choice(spec, key)[0] if detector is None else type(detector).__name__,
        seed=seed,
        series=series,
        altimeter_truth=vehicle.altimeter.truth.arrays(),
        metrics=metrics,
    )
