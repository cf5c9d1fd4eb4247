"""gap-bench cases from rotorpy (github:spencerfolk/rotorpy, MIT): its Multirotor, wrapped with a
withheld effect, flown by its own SE3 controller on hold / step-down / landing references.

The wrapper adds, outside rotorpy's model: ground-effect thrust per rotor (each rotor's own
height, Cheeseman-Bennett 1 / (1 - (k r / 4 z)^2) or an exponential 1 + a exp(-b z / r)),
battery sag (rotor speed scaled by V/V0, the voltage falling with the charge drawn, current
~ thrust^1.5), a GE-induced altimeter bias and stochastic GE-induced altimeter episodes
(Poisson onsets whose rate grows near the floor, raised-cosine bumps). rotorpy's own motor
time constant (tau_m) is raised for the lag cases; its own aerodynamics (``aero``: rotor
inflow drag k_z w v_z, parasitic drag c_Dz, raised) is the drag case and is off in the others,
since the diagnoser's nominal simulator has no drag (with it on, every case holds a vertical
drag of ~0.9 m/s^2 per m/s on the Hummingbird). The
vehicle flies on its (faulty) altimeter, as a real one flies on its estimate. The diagnoser is
told only the airframe (mass, rotor radius, arm, rotors) and rotorpy's nominal motor lag.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from lab.diagnose.generators.cases import GeneratorCase, split_plans
from lab.diagnose.pseudo_real import fit_command_delay_s
from simgap.logs import FlightLog
from simgap.stochastic import FAMILY as STOCHASTIC_FAMILY
from simgap.vehicle import VehicleDescription

DT_S = 0.01
"""Controller step (rotorpy's SE3 controller at 100 Hz)."""
SUBSTEPS = 2
"""Fixed-step RK4 substeps per controller step (5 ms: rotorpy's 5 ms motor constant is
resolved; scipy's solve_ivp per step, rotorpy's own way, costs ~6x more CPU)."""
LOG_EVERY = 1
"""A log row every LOG_EVERY steps (100 Hz)."""
ROTOR_SPEED_MAX_RAD_S = 800.0
"""Hummingbird rotors capped so that hover needs ~34 % of the maximum thrust."""
TRANSITION_S = 1.0
"""Minimum-jerk transition between two holds [s]."""
VISION_PERIOD_S = 1.0 / 15.0


@dataclass(frozen=True)
class Withheld:
    """The effect(s) the diagnoser is not told of (defaults: none)."""

    ground_effect: Mapping[str, Any] | None = None
    motor_tau_s: float | None = None
    drag_c_dz: float | None = None
    battery_sag_per_s: float = 0.0
    altimeter_bias_m: float = 0.0
    altimeter_decay_z_over_r: float = 1.0
    episode_rate_hz: float = 0.0
    episode_m: float = 0.0
    altimeter_noise_m: float = 0.002
    vision_noise_m: float = 0.003


KINDS: tuple[str, ...] = (
    "ground_effect_thrust",
    "none",
    "actuator_lag",
    "drag",
    "thrust_scale_drift",
    "altimeter_ground_effect",
    STOCHASTIC_FAMILY,
    "double:ground_effect_thrust+actuator_lag",
    "double:drag+thrust_scale_drift",
)


def _withheld_for(kind: str, rng: np.random.Generator) -> tuple[Withheld, tuple[str, ...]]:
    """Randomised withheld effect(s) of a case kind and the families to be named."""
    noise: dict[str, Any] = {
        "altimeter_noise_m": rng.uniform(0.001, 0.004),
        "vision_noise_m": rng.uniform(0.001, 0.005),
    }
    parts: dict[str, Any] = {}
    truth: tuple[str, ...] = ()
    names = kind.removeprefix("double:").split("+") if kind != "none" else []
    for name in names:
        if name == "ground_effect_thrust":
            if rng.random() < 0.5:
                parts["ground_effect"] = {"name": "cheeseman_bennett", "k": rng.uniform(1.0, 1.5)}
            else:
                parts["ground_effect"] = {
                    "name": "exponential", "a": rng.uniform(0.2, 0.4), "b": rng.uniform(0.6, 1.2)
                }  # fmt: skip
        elif name == "actuator_lag":
            parts["motor_tau_s"] = rng.uniform(0.02, 0.04)
        elif name == "drag":
            parts["drag_c_dz"] = rng.uniform(0.6, 1.0)
        elif name == "thrust_scale_drift":
            parts["battery_sag_per_s"] = rng.uniform(5e-4, 1.5e-3)
        elif name == "altimeter_ground_effect":
            parts["altimeter_bias_m"] = rng.uniform(0.05, 0.15) * rng.choice((-1.0, 1.0))
            parts["altimeter_decay_z_over_r"] = rng.uniform(0.5, 2.0)
        elif name == STOCHASTIC_FAMILY:
            parts["episode_rate_hz"] = rng.uniform(1.0, 2.0)
            parts["episode_m"] = rng.uniform(0.1, 0.25)
        else:
            raise ValueError(f"unknown rotorpy case kind {kind!r}; choose from {', '.join(KINDS)}")
        truth += (name,)
    return Withheld(**parts, **noise), truth


def cases(n: int, seed: int = 0, kinds: Sequence[str] = KINDS) -> list[GeneratorCase]:
    """``n`` rotorpy cases cycling through ``kinds``, parameters from ``seed``."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        kind = kinds[i % len(kinds)]
        withheld, truth = _withheld_for(kind, rng)
        out.append(GeneratorCase("rotorpy", i, kind, truth, withheld, int(rng.integers(2**31))))
    return out


def quad_params() -> dict[str, Any]:
    """rotorpy's AscTec Hummingbird parameters (0.5 kg, r = 0.10 m, arm 0.17 m)."""
    from rotorpy.vehicles.hummingbird_params import quad_params as hummingbird

    params = copy.deepcopy(hummingbird)
    params["rotor_speed_max"] = ROTOR_SPEED_MAX_RAD_S
    return params


@lru_cache(maxsize=1)
def nominal_vehicle() -> VehicleDescription:
    """What the diagnoser is told: the airframe, rotorpy's nominal motor lag, and the command
    timing identified once on a clean 24 s rotorpy flight (as gap-bench does for the project's
    simulator, :func:`lab.diagnose.pseudo_real.fit_command_delay_s`)."""
    p = quad_params()
    arm = float(np.linalg.norm(p["rotor_pos"]["r1"]))
    base = VehicleDescription.of(
        mass_kg=p["mass"],
        rotor_radius_m=p["rotor_radius"],
        arm_length_m=arm,
        n_rotors=p["num_rotors"],
        gravity_m_s2=9.81,
        motor_time_constant_s=p["tau_m"],
    )
    r = p["rotor_radius"]
    plan = Plan((12.0 * r, 6.0 * r, 9.0 * r, 4.0 * r), 6.0, False)
    clean = fly(plan, Withheld(), np.random.default_rng(12345), "calibration")
    return replace(base, command_delay_s=fit_command_delay_s(clean, base))


def ge_factor(z_over_r: np.ndarray, model: Mapping[str, Any] | None) -> np.ndarray:
    """Thrust in / out of ground effect at each rotor's height z/r (None: 1)."""
    if model is None:
        return np.ones_like(z_over_r)
    zr = np.maximum(z_over_r, 0.05)
    if model["name"] == "cheeseman_bennett":
        ratio = np.minimum(model["k"] / (4.0 * zr), 0.5)
        return 1.0 / (1.0 - ratio**2)
    return 1.0 + model["a"] * np.exp(-model["b"] * zr)


@dataclass
class Battery:
    """Rotor speed scale V/V0: the open-circuit voltage falls linearly with the charge drawn;
    current ~ (thrust / hover thrust)^1.5 (hover current drawn for ``sag_per_s`` drop/s)."""

    sag_per_s: float
    hover_thrust_n: float
    drawn_s: float = 0.0

    def scale(self) -> float:
        return max(1.0 - self.sag_per_s * self.drawn_s, 0.5)

    def draw(self, thrust_n: float, dt_s: float) -> None:
        self.drawn_s += (max(thrust_n, 0.0) / self.hover_thrust_n) ** 1.5 * dt_s


def _withheld_vehicle(params: dict[str, Any], w: Withheld, battery: Battery | None) -> Any:
    from rotorpy.vehicles.multirotor import Multirotor

    class WithheldMultirotor(Multirotor):  # type: ignore[misc]
        """rotorpy's Multirotor; each rotor's speed scaled by sqrt(GE factor) x V/V0."""

        def _s_dot_fn(self, t: float, s: np.ndarray, cmd: np.ndarray) -> np.ndarray:
            q = s[6:10]
            self._rotor_z = s[2] + (Rotation.from_quat(q).as_matrix() @ self.rotor_geometry.T)[2]
            return super()._s_dot_fn(t, s, cmd)

        def compute_body_wrench(
            self, body_rates: np.ndarray, rotor_speeds: np.ndarray, airspeed: np.ndarray
        ) -> tuple[np.ndarray, np.ndarray]:
            scale = np.sqrt(ge_factor(self._rotor_z / params["rotor_radius"], w.ground_effect))
            if battery is not None:
                scale = scale * battery.scale()
            return super().compute_body_wrench(body_rates, rotor_speeds * scale, airspeed)

        def step(self, state: dict[str, Any], control: dict[str, Any], t_step: float) -> Any:
            """rotorpy's Multirotor.step with solve_ivp replaced by fixed-step RK4."""
            cmd = np.clip(
                self.get_cmd_motor_speeds(state, control),
                self.rotor_speed_min,
                self.rotor_speed_max,
            )
            s = Multirotor._pack_state(state)
            h = t_step / SUBSTEPS
            for _ in range(SUBSTEPS):
                k1 = self._s_dot_fn(0.0, s, cmd)
                k2 = self._s_dot_fn(0.0, s + 0.5 * h * k1, cmd)
                k3 = self._s_dot_fn(0.0, s + 0.5 * h * k2, cmd)
                k4 = self._s_dot_fn(0.0, s + h * k3, cmd)
                s = s + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            new = Multirotor._unpack_state(s)
            new["q"] = new["q"] / np.linalg.norm(new["q"])
            if self._enable_ground and self._on_ground(new):
                new = self._handle_vehicle_on_ground(new)
            return new

    hover = math.sqrt(params["mass"] * 9.81 / (params["num_rotors"] * params["k_eta"]))
    state0 = {
        "x": np.zeros(3),
        "v": np.zeros(3),
        "q": np.array([0.0, 0.0, 0.0, 1.0]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(params["num_rotors"], hover),
    }
    return WithheldMultirotor(
        params,
        initial_state=state0,
        aero=w.drag_c_dz is not None,
        enable_ground=True,
    )


@dataclass(frozen=True)
class Plan:
    """Holds at ``heights_m`` for ``hold_s`` each, minimum-jerk steps between them; with
    ``land`` a final reference 0.3 m below the floor (the vehicle lands and sits 5 s)."""

    heights_m: tuple[float, ...]
    hold_s: float
    land: bool

    @property
    def duration_s(self) -> float:
        return len(self.heights_m) * self.hold_s + (5.0 + TRANSITION_S if self.land else 0.0)

    def targets(self) -> list[float]:
        return [*self.heights_m, -0.3] if self.land else list(self.heights_m)

    def reference(self, t: float) -> tuple[float, float, float]:
        """(z, vz, az) of the reference at ``t`` [m, m/s, m/s^2]."""
        targets = self.targets()
        k = min(int(t // self.hold_s), len(targets) - 1)
        z0 = targets[k - 1] if k > 0 else targets[0]
        z1 = targets[k]
        s = min(max((t - k * self.hold_s) / TRANSITION_S, 0.0), 1.0) if k > 0 else 1.0
        p = 10 * s**3 - 15 * s**4 + 6 * s**5
        dp = (30 * s**2 - 60 * s**3 + 30 * s**4) / TRANSITION_S if 0 < s < 1 else 0.0
        ddp = (60 * s - 180 * s**2 + 120 * s**3) / TRANSITION_S**2 if 0 < s < 1 else 0.0
        dz = z1 - z0
        return z0 + dz * p, dz * dp, dz * ddp


class AltimeterEpisodes:
    """Stochastic GE-induced altimeter episodes: onsets at rate ``rate_hz * exp(-(z/r)/2)``,
    each a raised-cosine bump of ``magnitude_m`` x U(0.5, 1) (random sign) lasting 0.3-1.0 s."""

    def __init__(self, rate_hz: float, magnitude_m: float, rng: np.random.Generator) -> None:
        self.rate_hz, self.magnitude_m, self.rng = rate_hz, magnitude_m, rng
        self.active: list[tuple[float, float, float]] = []  # (start, duration, amplitude)

    def offset(self, t: float, z_over_r: float, dt: float) -> float:
        if self.rng.random() < self.rate_hz * math.exp(-max(z_over_r, 0.0) / 2.0) * dt:
            amp = self.magnitude_m * self.rng.uniform(0.5, 1.0) * self.rng.choice((-1.0, 1.0))
            self.active.append((t, self.rng.uniform(0.3, 1.0), amp))
        self.active = [e for e in self.active if t < e[0] + e[1]]
        return sum(
            a * 0.5 * (1.0 - math.cos(2 * math.pi * (t - t0) / d)) for t0, d, a in self.active
        )


def fly(plan: Plan, w: Withheld, rng: np.random.Generator, name: str) -> FlightLog:
    """Fly ``plan`` in rotorpy with the withheld effect; the flight log in the contract."""
    from rotorpy.controllers.quadrotor_control import SE3Control

    params = quad_params()
    if w.motor_tau_s is not None:
        params["tau_m"] = w.motor_tau_s
    if w.drag_c_dz is not None:
        params["c_Dz"] = w.drag_c_dz
    r = params["rotor_radius"]
    weight = params["mass"] * 9.81
    battery = Battery(w.battery_sag_per_s, weight) if w.battery_sag_per_s else None
    vehicle = _withheld_vehicle(params, w, battery)
    controller = SE3Control(params)
    max_thrust = params["num_rotors"] * params["k_eta"] * ROTOR_SPEED_MAX_RAD_S**2
    episodes = AltimeterEpisodes(w.episode_rate_hz, w.episode_m, rng) if w.episode_rate_hz else None
    state = dict(vehicle.initial_state)
    state["x"] = np.array([0.0, 0.0, plan.heights_m[0]])
    n = int(plan.duration_s / DT_S)
    rows: dict[str, list[float]] = {c: [] for c in (
        "t", "z_ref", "vz_cmd", "thrust_cmd", "alt", "vz", "z_vision", "az", "roll", "pitch",
        "x", "y", "truth_z", "truth_vz",
    )}  # fmt: skip
    y_v = plan.heights_m[0]
    for i in range(n):
        t = i * DT_S
        z = float(state["x"][2])
        fault = w.altimeter_bias_m * math.exp(-max(z / r, 0.0) / w.altimeter_decay_z_over_r)
        if episodes is not None:
            fault += episodes.offset(t, z / r, DT_S)
        alt = z + fault + rng.normal(0.0, w.altimeter_noise_m)
        z_ref, vz_ref, az_ref = plan.reference(t)
        flat = {
            "x": np.array([0.0, 0.0, z_ref]),
            "x_dot": np.array([0.0, 0.0, vz_ref]),
            "x_ddot": np.array([0.0, 0.0, az_ref]),
            "x_dddot": np.zeros(3),
            "x_ddddot": np.zeros(3),
            "yaw": 0.0,
            "yaw_dot": 0.0,
            "yaw_ddot": 0.0,
        }
        seen = {**state, "x": np.array([state["x"][0], state["x"][1], alt])}
        control = controller.update(t, seen, flat)
        v_before = state["v"].copy()
        new = vehicle.step(state, control, DT_S)
        if battery is not None:
            battery.draw(float(control["cmd_thrust"]), DT_S)
        if i % round(VISION_PERIOD_S / DT_S) == 0:
            y_v = z + rng.normal(0.0, w.vision_noise_m)
        if i % LOG_EVERY == 0:
            rot = Rotation.from_quat(state["q"])
            b3 = rot.as_matrix()[:, 2]
            accel = (new["v"] - v_before) / DT_S + np.array([0.0, 0.0, 9.81])
            roll, pitch, _ = rot.as_euler("xyz")
            row = {
                "t": t, "z_ref": z_ref, "vz_cmd": vz_ref,
                "thrust_cmd": min(max(float(control["cmd_thrust"]) / max_thrust, 0.0), 1.0),
                "alt": alt, "vz": float(state["v"][2]) + rng.normal(0.0, 0.01), "z_vision": y_v,
                "az": float(b3 @ accel) + rng.normal(0.0, 0.05), "roll": roll, "pitch": pitch,
                "x": float(state["x"][0]), "y": float(state["x"][1]), "truth_z": z,
                "truth_vz": float(state["v"][2]),
            }  # fmt: skip
            for c, v in row.items():
                rows[c].append(float(v))
        state = new
    cols = {c: np.asarray(v) for c, v in rows.items()}
    return FlightLog(name, cols, source=f"rotorpy:{name}")


def fly_case(case: GeneratorCase) -> tuple[list[FlightLog], list[FlightLog]]:
    """Train and test flights of a case (disjoint heights), seeded by the case."""
    rng = np.random.default_rng(case.seed)
    r = quad_params()["rotor_radius"]
    out: list[list[FlightLog]] = []
    for role, plans in zip(("train", "test"), split_plans(r, rest_height_m=0.0), strict=True):
        out.append(
            [
                fly(
                    Plan(tuple(h), hold, land), case.withheld, rng, f"rotorpy{case.index}-{role}{i}"
                )
                for i, (h, hold, land) in enumerate(plans)
            ]
        )
    return out[0], out[1]
