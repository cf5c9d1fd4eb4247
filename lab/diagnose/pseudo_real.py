"""Pseudo-real flight logs from the project's simulator (``sitl.vehicle.SimVehicle``).

A flight is a reference profile (holds at several heights, step descents, a landing, or a
pass over a table) flown by the thesis's outer PD loop (``plugins.controllers`` "pd", eq. 5.22)
on vision altitude (``lab.sim.vision``) at 20 Hz, with the hidden effects injected through the
same plugins the simulator uses (``ground_effect``, ``altimeter.fault``, ``effects``, world
ceiling/boxes). Logged at 200 Hz in the flight-log contract.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import numpy as np

from core.settings import Settings
from core.vehicle_settings import BoxSettings, PluginChoice, VehicleSettings
from lab.sim.vision import VisionAltitude
from plugins.base import NO_DETECTION, AltitudeMeasurements, Reference
from plugins.controllers import CONTROLLERS
from simgap.candidates import build_library
from simgap.channels import build_channels, estimate_vehicle_thrust, flight_signals
from simgap.fit import _Model, fit_model
from simgap.logs import FlightLog
from simgap.vehicle import VehicleDescription
from sitl.vehicle import SimVehicle

LOG_RATE_HZ = 200.0
OUTER_PERIOD_S = 0.05
VISION_PERIOD_S = 1.0 / 15.0
MAX_VX_M_S = 0.4
KP_X = 0.8
SETTLE_S = 1.0
"""Simulated before logging starts, so the loops have settled on the first logged sample."""


BEBOP = VehicleSettings(name="bebop-0.5kg")
MID = VehicleSettings(
    name="quad-1.5kg", mass_kg=1.5, rotor_radius_m=0.127, arm_length_m=0.2,
    inertia_kg_m2=(0.015, 0.015, 0.028),
)  # fmt: skip
"""The bench's two vehicle sizes (the project's airframe description)."""


@dataclass(frozen=True)
class Hidden:
    """What the simulator adds on top of the nominal model (what the diagnoser must find).

    ground_effect: GE model and params (None: no GE thrust); fault: altimeter fault plugin;
    effects: effect plugins; ceiling_m / box: world geometry the effects need.
    """

    ground_effect: tuple[str, Mapping[str, Any]] | None = None
    fault: tuple[str, Mapping[str, Any]] | None = None
    effects: tuple[tuple[str, Mapping[str, Any]], ...] = ()
    ceiling_m: float | None = None
    box: tuple[float, float, float] | None = None
    """(x_min, x_max, height) of a table across the flight path [m]."""


@dataclass(frozen=True)
class FlightPlan:
    """Reference as (start time [s], z_ref [m], x_ref [m]) breakpoints, held until the next."""

    name: str
    duration_s: float
    start_z_m: float
    points: tuple[tuple[float, float, float], ...]
    notes: Mapping[str, Any] = field(default_factory=dict)

    def reference(self, t_s: float) -> tuple[float, float]:
        z, x = self.start_z_m, 0.0
        for t0, zr, xr in self.points:
            if t_s >= t0:
                z, x = zr, xr
        return z, x


def holds_plan(heights_m: Sequence[float], hold_s: float, start_z_m: float) -> FlightPlan:
    """Holds at each height in turn (steps between them)."""
    pts = tuple((i * hold_s, float(h), 0.0) for i, h in enumerate(heights_m))
    return FlightPlan("holds", len(heights_m) * hold_s, start_z_m, pts)


def landing_plan(heights_m: Sequence[float], hold_s: float, start_z_m: float) -> FlightPlan:
    """Holds, then a reference below the floor: the vehicle lands and sits for 3 s."""
    plan = holds_plan(heights_m, hold_s, start_z_m)
    t_land = plan.duration_s
    return FlightPlan("landing", t_land + 6.0, start_z_m, (*plan.points, (t_land, -0.3, 0.0)))


def table_pass_plan(z_m: float, x_end_m: float, duration_s: float) -> FlightPlan:
    """Fly out to ``x_end_m`` and back at a constant height (over a table on the way)."""
    half = duration_s / 2.0
    return FlightPlan(
        "table-pass", duration_s, z_m, ((0.0, z_m, 0.0), (2.0, z_m, x_end_m), (half, z_m, 0.0))
    )


def make_settings(
    airframe: VehicleSettings, hidden: Hidden, noise: Mapping[str, float]
) -> Settings:
    """Project settings for one pseudo-real vehicle (default settings + hidden effects)."""
    s = Settings(vehicle=airframe)
    s.camera.enabled = False
    s.altimeter.noise_m = float(noise.get("altimeter_m", s.altimeter.noise_m))
    ge = hidden.ground_effect or ("none", {})
    s.ground_effect = PluginChoice(name=ge[0], params=dict(ge[1]))
    fault = hidden.fault or ("none", {})
    s.altimeter.fault = PluginChoice(name=fault[0], params=dict(fault[1]))
    s.effects = [PluginChoice(name=n, params=dict(p)) for n, p in hidden.effects]
    s.world.ceiling_m = hidden.ceiling_m
    if hidden.box is not None:
        x0, x1, h = hidden.box
        s.world.boxes = [BoxSettings(x_min_m=x0, x_max_m=x1, y_min_m=-2.0, y_max_m=2.0, height_m=h)]
    return s


@lru_cache(maxsize=8)
def nominal_vehicle(airframe: VehicleSettings, ground_effect: str = "none") -> VehicleDescription:
    """What the user of the simulator knows of it: the airframe (with its motor lag), its GE
    model, and its command timing (identified once on a clean simulated flight: the delay from
    the logged thrust command to the rotors, which the attitude-rate mixing adds)."""
    base = VehicleDescription(airframe=airframe, ground_effect=ground_effect)
    return replace(base, command_delay_s=_command_delay_s(airframe, base))


def _command_delay_s(airframe: VehicleSettings, vehicle: VehicleDescription) -> float:
    """Fit the command latency of the dynamics channel on a clean 24 s flight of the sim."""
    plan = holds_plan(height_grid(airframe, (12.0, 6.0, 9.0, 4.0)), 6.0, 1.0)
    hidden = Hidden(ground_effect=(vehicle.ground_effect, {}))
    log = fly(plan, airframe, hidden, np.random.default_rng(12345), name="calibration")
    return fit_command_delay_s(log, vehicle)


def fit_command_delay_s(log: FlightLog, vehicle: VehicleDescription) -> float:
    """The delay [s] from the logged thrust command to the thrust, fitted on a clean flight
    (the latency family on the dynamics channel)."""
    sig = flight_signals(log, vehicle)
    ch = build_channels(sig, vehicle, estimate_vehicle_thrust([sig], vehicle))["dynamics"]
    lib = build_library(vehicle, {"dynamics": [ch]})
    latency = next(c for c in lib.for_channel("dynamics") if c.family == "latency")
    none = next(c for c in lib.for_channel("dynamics") if c.family == "none")
    params, _ = fit_model(_Model.of([latency], none), [ch])
    return float(params["delay_s"])


def fly(
    plan: FlightPlan,
    airframe: VehicleSettings,
    hidden: Hidden,
    rng: np.random.Generator,
    noise: Mapping[str, float] | None = None,
    name: str = "flight",
) -> FlightLog:
    """Fly ``plan`` in the simulator with ``hidden`` effects; the log in the contract.

    ``noise``: altimeter_m, vision_m (std [m]), vision_period_s, vision_delay_s [s].
    """
    noise = noise or {}
    settings = make_settings(airframe, hidden, noise)
    sim_rng, vision_rng = rng.spawn(2)
    vehicle = SimVehicle(settings, sim_rng)
    vehicle.hover_at((0.0, 0.0, plan.start_z_m))
    vision = VisionAltitude(
        float(noise.get("vision_period_s", VISION_PERIOD_S)),
        float(noise.get("vision_delay_s", 0.0)),
        float(noise.get("vision_m", 0.003)),
        vision_rng,
    )
    controller = CONTROLLERS.create("pd", kp1=1.0, kd1=0.1)
    controller.reset()
    steps_per_log = round(1.0 / (LOG_RATE_HZ * vehicle.dt_s))
    logs_per_outer = round(OUTER_PERIOD_S * LOG_RATE_HZ)
    n = int(plan.duration_s * LOG_RATE_HZ)
    max_thrust = settings.vehicle.max_thrust_n
    cols = {c: np.empty(n) for c in (
        "t", "z_ref", "vz_cmd", "thrust_cmd", "alt", "vz", "z_vision", "az", "roll", "pitch",
        "x", "y", "truth_z", "truth_vz",
    )}  # fmt: skip
    vz_cmd = 0.0
    y_v = (0.0, plan.start_z_m)
    vehicle.set_velocity_target((0.0, 0.0, 0.0))
    vehicle.step(round(SETTLE_S / vehicle.dt_s))
    t_start = vehicle.t_s
    for i in range(n):
        t = vehicle.t_s
        truth = vehicle.truth
        vision.observe(t, float(truth.pos_m[2]))
        y_v = vision.latest(t) or y_v
        est = vehicle.estimate
        if i % logs_per_outer == 0:
            z_ref, x_ref = plan.reference(t - t_start)
            meas = AltitudeMeasurements(
                t, float(est.pos_m[2]), float(est.vel_m_s[2]), y_v[1], None, y_v[0]
            )
            vz_cmd = controller.update(meas, Reference(z_ref), NO_DETECTION)
            vx_cmd = max(-MAX_VX_M_S, min(MAX_VX_M_S, KP_X * (x_ref - float(est.pos_m[0]))))
            vehicle.set_velocity_target((vx_cmd, 0.0, vz_cmd))
        # run the loops due at t first, so the row holds what acts from t on
        vehicle.step(1)
        est = vehicle.estimate
        q = truth.q_body_to_world
        fx, fy, fz = vehicle.attitude.thrust_world_n
        bz = (2.0 * (q[1] * q[3] + q[0] * q[2]), 2.0 * (q[2] * q[3] - q[0] * q[1]),
              1.0 - 2.0 * (q[1] ** 2 + q[2] ** 2))  # fmt: skip
        roll, pitch, _ = truth.euler_rad
        imu = vehicle.imu
        row = {
            "t": t - t_start,
            "z_ref": plan.reference(t - t_start)[0],
            "vz_cmd": vz_cmd,
            "thrust_cmd": min(max(fx * bz[0] + fy * bz[1] + fz * bz[2], 0.0) / max_thrust, 1.0),
            "alt": float(est.pos_m[2]),
            "vz": float(est.vel_m_s[2]),
            "z_vision": y_v[1],
            "az": float(imu.accel_body_m_s2[2]),
            "roll": roll,
            "pitch": pitch,
            "x": float(truth.pos_m[0]),
            "y": float(truth.pos_m[1]),
            "truth_z": float(truth.pos_m[2]),
            "truth_vz": float(truth.vel_m_s[2]),
        }
        for c, v in row.items():
            cols[c][i] = v
        vehicle.step(steps_per_log - 1)
    return FlightLog(name, cols, source=f"sim:{plan.name}:{airframe.name}")


def rest_height_m() -> float:
    """Height of the centre of mass when the simulated vehicle sits on the floor [m]."""
    return float(Settings().vehicle.rest_height_m)


def height_grid(airframe: VehicleSettings, z_over_r: Sequence[float]) -> list[float]:
    """Heights [m] for z/r values (r rotor radius), never below 2 cm above the resting height."""
    floor = rest_height_m() + 0.02
    return [max(floor, k * airframe.rotor_radius_m) for k in z_over_r]
