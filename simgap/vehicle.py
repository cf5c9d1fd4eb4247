"""The vehicle the logs come from, and what of it can be estimated from the logs.

Given by a file (YAML/JSON mapping, or a project ``config.yaml`` whose ``vehicle`` and
``ground_effect`` sections are used) or by ``--vehicle key=value,...``. The thrust map
(thrust [N] = max_thrust_n * thrust_cmd) is estimated from data far from the ground when
not given.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import ValidationError

from core.vehicle_settings import VehicleSettings
from plugins.base import FloatArray

NOMINAL_AIRFRAME = VehicleSettings(name="logged vehicle", motor_time_constant_s=0.0)
"""The airframe of a logged vehicle until it is described: a Bebop 2's size and no motor lag
(the diagnoser finds a lag the logs show)."""

DESCRIPTION_KEYS = ("max_thrust_n", "ground_effect", "command_delay_s", "rest_height_m")
"""The keys of a description beyond the airframe's (``VehicleSettings``) fields."""


@dataclass(frozen=True, slots=True)
class VehicleDescription:
    """The logged vehicle and the nominal simulator model it is compared with.

    airframe: the project's one vehicle description (:class:`core.vehicle_settings.VehicleSettings`;
    of it the diagnoser uses mass, gravity, rotor radius, arm, rotor count and the motor lag
    the simulator already has); max_thrust_n: collective thrust at thrust_cmd = 1 [N] (None:
    estimate it; the airframe's thrust_to_weight is not used); ground_effect: the GE thrust
    model the simulator already has (registry name, "none" if it has none); command_delay_s:
    the simulator's own delay from a logged thrust command to the rotors [s]; rest_height_m:
    logged height when sitting on the floor (None: taken from the logs' resting segments, if
    any).
    """

    airframe: VehicleSettings = NOMINAL_AIRFRAME
    max_thrust_n: float | None = None
    ground_effect: str = "none"
    command_delay_s: float = 0.0
    rest_height_m: float | None = None

    def __post_init__(self) -> None:
        if self.max_thrust_n is not None and not self.max_thrust_n > 0.0:
            raise ValueError(f"vehicle max_thrust_n must be > 0, got {self.max_thrust_n}")
        if self.rest_height_m is not None and self.rest_height_m < 0.0:
            raise ValueError("vehicle rest_height_m must be >= 0")
        if self.command_delay_s < 0.0:
            raise ValueError("vehicle command_delay_s must be >= 0")

    @classmethod
    def of(cls, **keys: Any) -> VehicleDescription:
        """The nominal description with airframe fields and ``DESCRIPTION_KEYS`` set by name."""
        return vehicle_from_mapping(keys, "VehicleDescription.of")


VEHICLE_KEYS = (*(k for k in VehicleSettings.model_fields if k != "name"), *DESCRIPTION_KEYS)


def _none_or_float(key: str, raw: Any) -> float | None:
    if raw is None or (isinstance(raw, str) and raw.lower() == "none"):
        return None
    return float(raw)


def vehicle_from_mapping(
    data: Mapping[str, Any], source: str = "--vehicle", base: VehicleDescription | None = None
) -> VehicleDescription:
    """``base`` (default: the nominal description) with the keys of ``data``: airframe fields
    and ``DESCRIPTION_KEYS``; unknown keys and bad values raise ValueError naming the key."""
    unknown = sorted(set(data) - set(VEHICLE_KEYS))
    if unknown:
        raise ValueError(f"{source}: unknown vehicle key(s) {unknown}; allowed: {VEHICLE_KEYS}")
    base = base or VehicleDescription()
    own = {k: v for k, v in data.items() if k in DESCRIPTION_KEYS}
    frame = {k: v for k, v in data.items() if k not in DESCRIPTION_KEYS}
    try:
        airframe = VehicleSettings.model_validate(base.airframe.model_dump() | frame)
    except ValidationError as err:
        first = err.errors()[0]
        key = ".".join(map(str, first["loc"])) or "vehicle"
        raise ValueError(f"{source}: vehicle {key}={data.get(key)!r}: {first['msg']}") from None
    values: dict[str, Any] = {}
    for key, raw in own.items():
        try:
            if key == "ground_effect":
                values[key] = str(raw)
            elif key == "command_delay_s":
                values[key] = float(raw)
            else:
                values[key] = _none_or_float(key, raw)
        except ValueError as err:
            raise ValueError(f"{source}: vehicle {key}={raw!r}: {err}") from None
    try:
        return replace(base, airframe=airframe, **values)
    except ValueError as err:
        raise ValueError(f"{source}: {err}") from None


def parse_vehicle(
    text: str | None, file: str | Path | None = None, base: VehicleDescription | None = None
) -> VehicleDescription:
    """The vehicle from an optional file, then ``key=value,...`` overrides."""
    vehicle = base or VehicleDescription()
    if file is not None:
        vehicle = load_vehicle_file(file)
    if text:
        pairs: dict[str, Any] = {}
        for item in text.split(","):
            key, sep, value = (s.strip() for s in item.partition("="))
            if not sep or not key:
                raise ValueError(f"--vehicle item {item!r} must look like key=value")
            pairs[key] = value
        vehicle = vehicle_from_mapping(pairs, base=vehicle)
    return vehicle


def load_vehicle_file(path: str | Path) -> VehicleDescription:
    """A YAML/JSON vehicle mapping, or a project config.yaml (its vehicle + ground_effect)."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{p}: no such vehicle file")
    text = p.read_text(encoding="utf-8")
    data = json.loads(text) if p.suffix.lower() == ".json" else yaml.safe_load(text)
    if not isinstance(data, dict):
        raise ValueError(f"{p}: a vehicle file must hold a mapping")
    if "vehicle" in data and isinstance(data["vehicle"], dict):
        section = data["vehicle"]
        mapped = {
            k: section[k]
            for k in (
                "mass_kg", "rotor_radius_m", "arm_length_m", "n_rotors", "gravity_m_s2",
                "motor_time_constant_s",
            )
            if k in section
        }  # fmt: skip
        ge = data.get("ground_effect")
        if isinstance(ge, dict) and "name" in ge:
            mapped["ground_effect"] = ge["name"]
        return vehicle_from_mapping(mapped, str(p))
    return vehicle_from_mapping(data, str(p))


@dataclass(frozen=True, slots=True)
class ThrustMapEstimate:
    """Thrust map scale estimated far from the ground (z/R >= min_z_over_r).

    max_thrust_n: thrust at thrust_cmd = 1 [N] with its 95 % interval; hover_thrust_cmd:
    thrust_cmd that holds the weight out of ground effect; n_samples: samples used.
    """

    max_thrust_n: float
    ci95_n: tuple[float, float]
    hover_thrust_cmd: float
    n_samples: int
    min_z_over_r: float
    given: bool = False
    per_flight_n: Mapping[str, float] = field(default_factory=dict)
    """T_max [N] of the flights whose own far-from-ground samples give it, when the flights'
    maps differ (battery state): see :func:`simgap.channels.per_flight_thrust`."""
    heterogeneity_p: float | None = None
    """p-value of Cochran's Q test of equal per-flight thrust maps (None: not tested)."""
    per_flight_t_s: Mapping[str, float] = field(default_factory=dict)
    """Mean time [s, the log's clock] of the far samples each per-flight map comes from."""

    def for_log(self, name: str) -> float:
        """T_max [N] for one flight: its own when the flights differ, else the common one."""
        return self.per_flight_n.get(name, self.max_thrust_n)

    def measured_at_s(self, name: str, log_start_s: float) -> float:
        """When [s, the log's clock] the flight's map was measured: its own far samples' mean
        time, or the log's start for the common map (whose level the fits' thrust scale
        sets). A thrust drift within the flight is relative to the thrust at that time."""
        return self.per_flight_t_s.get(name, log_start_s)


def estimate_thrust_map(
    effective_cmd: FloatArray,
    specific_force_m_s2: FloatArray,
    vehicle: VehicleDescription,
    min_z_over_r: float,
    block: int,
) -> ThrustMapEstimate:
    """Least-squares thrust map through the origin: m (a + g) = T_max * effective_cmd.

    ``effective_cmd`` is thrust_cmd times tilt cosine (and the nominal GE ratio) on samples
    already restricted to z/R >= min_z_over_r; ``block`` is the residual correlation length in
    samples used to widen the interval for autocorrelation.
    """
    u = np.asarray(effective_cmd, dtype=np.float64)
    f = vehicle.airframe.mass_kg * np.asarray(specific_force_m_s2, dtype=np.float64)
    if len(u) < 10 or float(np.sum(u * u)) <= 0.0:
        raise ValueError(
            f"thrust map: too few samples far from the ground (z/R >= {min_z_over_r:g}) with a "
            "thrust command; give it with --vehicle max_thrust_n=..."
        )
    k = float(np.sum(u * f) / np.sum(u * u))
    resid = f - k * u
    n_eff = max(len(u) / max(block, 1), 2.0)
    se = float(np.sqrt(np.sum(resid**2) / (len(u) - 1) / np.sum(u * u) * len(u) / n_eff))
    return ThrustMapEstimate(
        max_thrust_n=k,
        ci95_n=(k - 1.96 * se, k + 1.96 * se),
        hover_thrust_cmd=vehicle.airframe.weight_n / k,
        n_samples=len(u),
        min_z_over_r=min_z_over_r,
    )
