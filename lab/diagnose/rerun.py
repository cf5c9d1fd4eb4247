"""Re-run the simulator with the found effects: the closure a simulator user sees.

Each test flight's commands are replayed through the project's simulator
(:func:`lab.diagnose.pseudo_real.fly`: ``sitl.vehicle.SimVehicle`` flown by the thesis's outer
PD loop on 15 Hz vision) twice: with the nominal vehicle, and with the exported config
fragment (:mod:`simgap.export`) added. The commands are the logged height reference
``z_ref`` and the logged x path (the outer loop closes on the simulated vision, as the real
vehicle closed on its own). Reported per z/R band (R = r, bands of the real height):

- height RMSE between the simulated and the real flight, before / after;
- the 1-Wasserstein distance between the simulated and real tracking-error distributions
  (height - z_ref), before / after: the measure for a random effect, whose episodes cannot
  coincide in time with the real ones.

Belongs with the tools that run the simulator (lab: pseudo_real, gapbench), not with the live
diagnoser.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.stats import wasserstein_distance

from core.vehicle_settings import VehicleSettings
from lab.diagnose.pseudo_real import BEBOP, Hidden, fly
from simgap.logs import FlightLog
from simgap.vehicle import VehicleDescription
from simgap.where import Z_OVER_R_EDGES

MIN_BAND_SAMPLES = 200


@dataclass(frozen=True)
class LogReplay:
    """A flight plan read from a log: z_ref held between rows, x followed as logged."""

    name: str
    duration_s: float
    start_z_m: float
    t: np.ndarray
    z_ref: np.ndarray
    x: np.ndarray

    def reference(self, t_s: float) -> tuple[float, float]:
        i = max(0, min(int(np.searchsorted(self.t, t_s, side="right")) - 1, len(self.t) - 1))
        return float(self.z_ref[i]), float(self.x[i])


def replay_plan(log: FlightLog) -> LogReplay:
    """The log's commands as a plan (needs ``z_ref`` and a height)."""
    if not log.has("z_ref"):
        raise ValueError(f"{log.name}: the simulator re-run replays z_ref; the log has none")
    t = log["t"] - float(log["t"][0])
    height = next((log[c] for c in ("truth_z", "z_vision", "alt") if log.has(c)), log["z_ref"])
    x = log["x"] if log.has("x") else np.zeros(len(t))
    return LogReplay(log.name, float(t[-1]), float(height[0]), t, log["z_ref"], x - float(x[0]))


def airframe_of(vehicle: VehicleDescription) -> VehicleSettings:
    """The simulator airframe of a vehicle description: the Bebop 2 with the vehicle's mass,
    rotor radius and arm, inertia scaled by mass x arm^2."""
    a = vehicle.airframe
    k = (a.mass_kg * a.arm_length_m**2) / (BEBOP.mass_kg * BEBOP.arm_length_m**2)
    ix, iy, iz = (float(i * k) for i in BEBOP.inertia_kg_m2)
    return BEBOP.model_copy(
        update={
            "name": f"{a.mass_kg:g}kg", "mass_kg": a.mass_kg, "rotor_radius_m": a.rotor_radius_m,
            "arm_length_m": a.arm_length_m, "inertia_kg_m2": (ix, iy, iz),
        }
    )  # fmt: skip


def hidden_of(fragment: Mapping[str, Any], vehicle: VehicleDescription) -> Hidden:
    """The simulator additions of a config fragment on top of the nominal vehicle's GE model."""
    ge = fragment.get("ground_effect")
    fault = fragment.get("altimeter", {}).get("fault")
    return Hidden(
        ground_effect=(ge["name"], ge["params"]) if ge else (vehicle.ground_effect, {}),
        fault=(fault["name"], fault["params"]) if fault else None,
        effects=tuple((e["name"], e["params"]) for e in fragment.get("effects", ())),
        ceiling_m=fragment.get("world", {}).get("ceiling_m"),
    )


@dataclass(frozen=True, slots=True)
class TrajectoryBand:
    """One z/R band of the re-run: height RMSE sim vs real [m] and tracking-error
    Wasserstein distance [m], before (nominal) / after (with the found effects)."""

    lo: float
    hi: float
    n: int
    rmse_before_m: float
    rmse_after_m: float
    w_before_m: float
    w_after_m: float


@dataclass(frozen=True)
class RerunResult:
    bands: tuple[TrajectoryBand, ...]
    rmse_before_m: float
    rmse_after_m: float
    w_before_m: float
    w_after_m: float
    flights: int

    @property
    def closure_rmse(self) -> float:
        b = self.rmse_before_m
        return 1.0 - self.rmse_after_m / b if b > 0 else 0.0

    @property
    def closure_w(self) -> float:
        b = self.w_before_m
        return 1.0 - self.w_after_m / b if b > 0 else 0.0


def _height(log: FlightLog) -> np.ndarray:
    return next(log[c] for c in ("truth_z", "z_vision", "alt") if log.has(c))


def rerun(
    test: Sequence[FlightLog],
    vehicle: VehicleDescription,
    fragment: Mapping[str, Any],
    seed: int = 0,
) -> RerunResult:
    """Replay every test flight with and without ``fragment``; the trajectory gap per band."""
    airframe = airframe_of(vehicle)
    nominal = hidden_of({}, vehicle)
    found = hidden_of(fragment, vehicle)
    real_z: list[np.ndarray] = []
    real_e: list[np.ndarray] = []
    sims: dict[str, tuple[list[np.ndarray], list[np.ndarray]]] = {
        "before": ([], []),
        "after": ([], []),
    }
    for i, log in enumerate(test):
        plan = replay_plan(log)
        t = log["t"] - float(log["t"][0])
        z = _height(log)
        real_z.append(z)
        real_e.append(z - log["z_ref"])
        for key, hidden in (("before", nominal), ("after", found)):
            rng = np.random.default_rng([seed, i])
            sim = fly(plan, airframe, hidden, rng, name=f"{log.name}-{key}")  # type: ignore[arg-type]
            zs = np.interp(t, sim["t"], sim["truth_z"])
            sims[key][0].append(zs)
            sims[key][1].append(zs - np.interp(t, sim["t"], sim["z_ref"]))
    zr = np.concatenate(real_z) / vehicle.airframe.rotor_radius_m
    zreal, ereal = np.concatenate(real_z), np.concatenate(real_e)
    zb, eb = (np.concatenate(x) for x in sims["before"])
    za, ea = (np.concatenate(x) for x in sims["after"])
    bands = []
    for lo, hi in itertools.pairwise(Z_OVER_R_EDGES):
        sel = (zr >= lo) & (zr < hi)
        if sel.sum() < MIN_BAND_SAMPLES:
            continue
        bands.append(
            TrajectoryBand(
                lo, hi, int(sel.sum()),
                _rms(zb[sel] - zreal[sel]), _rms(za[sel] - zreal[sel]),
                float(wasserstein_distance(eb[sel], ereal[sel])),
                float(wasserstein_distance(ea[sel], ereal[sel])),
            )
        )  # fmt: skip
    return RerunResult(
        tuple(bands),
        _rms(zb - zreal),
        _rms(za - zreal),
        float(wasserstein_distance(eb, ereal)),
        float(wasserstein_distance(ea, ereal)),
        len(test),
    )


def _rms(x: np.ndarray) -> float:
    return float(math.sqrt(np.mean(x**2))) if len(x) else 0.0


def rerun_json(result: RerunResult) -> dict[str, Any]:
    return {
        "flights": result.flights,
        "height_rmse_m": {"before": result.rmse_before_m, "after": result.rmse_after_m},
        "closure_rmse": result.closure_rmse,
        "tracking_error_wasserstein_m": {"before": result.w_before_m, "after": result.w_after_m},
        "closure_wasserstein": result.closure_w,
        "bands": [
            {
                "z_over_R": [b.lo, b.hi if math.isfinite(b.hi) else None],
                "n": b.n,
                "rmse_before_m": b.rmse_before_m,
                "rmse_after_m": b.rmse_after_m,
                "w_before_m": b.w_before_m,
                "w_after_m": b.w_after_m,
            }
            for b in result.bands
        ],
    }
