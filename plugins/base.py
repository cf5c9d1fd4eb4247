"""Tiny interfaces shared by every plugin kind. SI units, world frame z up."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class ParamSpec:
    """A fittable plugin parameter: default value and the bounds a fit may search in."""

    default: float
    lower: float
    upper: float
    unit: str = ""


def resolve_params(
    owner: str, specs: dict[str, ParamSpec], params: dict[str, float]
) -> dict[str, float]:
    """Every parameter of ``specs`` as a float: given value or default, checked in bounds.

    Unknown names and out-of-bounds values raise ValueError naming ``owner`` and the key.
    """
    unknown = sorted(set(params) - set(specs))
    if unknown:
        raise ValueError(f"{owner}: unknown parameter(s) {unknown}; allowed: {sorted(specs)}")
    values = {k: float(params.get(k, spec.default)) for k, spec in specs.items()}
    for k, v in values.items():
        if not specs[k].lower <= v <= specs[k].upper:
            raise ValueError(f"{owner}: {k}={v} outside [{specs[k].lower}, {specs[k].upper}]")
    return values


@dataclass(frozen=True, slots=True)
class RotorGeometry:
    """Geometry a proximity-effect model may need.

    rotor_radius_m: propeller radius r; arm_length_m: centre of mass to rotor axis.
    """

    rotor_radius_m: float
    arm_length_m: float
    n_rotors: int = 4

    @property
    def adjacent_spacing_m(self) -> float:
        """d in thesis eq. (3.13): distance between adjacent rotor axes."""
        return 2.0 * self.arm_length_m * math.sin(math.pi / self.n_rotors)

    @property
    def diagonal_spacing_m(self) -> float:
        """b in thesis eq. (3.13): distance between opposite rotor axes."""
        return 2.0 * self.arm_length_m


@runtime_checkable
class GroundEffectModel(Protocol):
    """Thrust ratio T_IGE / T_OGE of each rotor from its hub height above the surface below."""

    parameters: ClassVar[dict[str, ParamSpec]]

    def thrust_ratio(self, height_m: ArrayLike, airspeed_m_s: float = 0.0) -> FloatArray: ...


@dataclass(frozen=True, slots=True)
class AltimeterContext:
    """What an altimeter fault model sees at one sample.

    height_m: true height of the sensor above the surface directly below it;
    altitude_m: true height above the floor (the quantity the altimeter should report);
    surface_m: height of the surface below the sensor above the floor (0 on the floor);
    thrust_over_weight: the thrust the rotors produce (ground effect included) over the
    vehicle's weight [-]: 1 in hover, 0 with the rotors stopped. The GE pressure faults need
    rotor wash and scale with it (:attr:`rotor_wash`); callers without rotor thrust (the
    reduced z-axis model, which always flies) leave it at 1.
    """

    t_s: float
    altitude_m: float
    height_m: float
    surface_m: float
    vz_m_s: float
    rotor_radius_m: float
    thrust_over_weight: float = 1.0

    @property
    def rotor_wash(self) -> float:
        """Strength of the rotor wash under the vehicle relative to hover [-], >= 0.

        The GE altimeter fault is the pressurised air and turbulence of the rotors' downwash
        meeting the ground under the vehicle (thesis ch. 1 fig. 1-1 and 5.2.3: "the
        high-pressure zone below the drone affects the barometer", the upwash on the body
        near the ground). By momentum theory the pressure in the wash is the disc loading
        T / A, so it scales linearly with the thrust: 1 in hover, 0 on a parked, disarmed
        vehicle.
        """
        return max(self.thrust_over_weight, 0.0)


@runtime_checkable
class AltimeterFault(Protocol):
    """Additive altimeter fault: y_r = z + delta (thesis eq. 5.17). Stateful, seeded by reset."""

    def reset(self, rng: np.random.Generator) -> None: ...

    def delta(self, ctx: AltimeterContext) -> float: ...


@dataclass(frozen=True, slots=True)
class AltitudeMeasurements:
    """Outer-loop inputs (eq. 5.17): y_r altimeter [m], y_i inertial vz [m/s], y_v vision [m].

    t_r_s / t_v_s: when the held y_r / y_v were sampled (the altimeter publishes every 0.2 s,
    vision at its own rate); None means "sampled at t_s". Rates d/dt y_r and d/dt y_v are taken
    over the real interval between two new samples, so callers that hold a value must say when
    it was sampled.
    """

    t_s: float
    y_r_m: float
    y_i_m_s: float
    y_v_m: float
    t_r_s: float | None = None
    t_v_s: float | None = None


@dataclass(frozen=True, slots=True)
class Reference:
    """Altitude reference z_ref [m] with its first and second derivatives."""

    z_m: float
    vz_m_s: float = 0.0
    az_m_s2: float = 0.0


@dataclass(frozen=True, slots=True)
class Detection:
    """A detector's verdict at one outer-loop step.

    residual: (r1, r2) of eq. (5.18) [m, m/s]; j: eq. (5.19); delta_m / delta_rate_m_s: the
    estimated altimeter bias and its rate (r2 for the residual detector) used by FTC 1.
    """

    fault: bool
    j: float
    residual: tuple[float, float]
    delta_m: float
    delta_rate_m_s: float


NO_DETECTION = Detection(fault=False, j=0.0, residual=(0.0, 0.0), delta_m=0.0, delta_rate_m_s=0.0)


@runtime_checkable
class Detector(Protocol):
    """Altimeter fault detector run at the outer-loop rate."""

    def reset(self) -> None: ...

    def update(self, meas: AltitudeMeasurements) -> Detection: ...


@runtime_checkable
class OuterLoop(Protocol):
    """Outer-loop law: returns the vertical velocity command v_ref [m/s] sent to the inner loop."""

    def reset(self) -> None: ...

    def update(self, meas: AltitudeMeasurements, ref: Reference, detection: Detection) -> float: ...
