"""Steady ground-effect altimeter bias vs height: the mean of the GE altimeter fault."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from plugins.base import AltimeterContext, FloatArray, ParamSpec, RotorGeometry, resolve_params
from plugins.effects import EFFECTS
from plugins.faults import ALTIMETER_FAULTS

RADIUS_SCALE = 4.0
"""R = 4 r, the effective radius of eq. (5.36)."""

PARAMETERS: dict[str, ParamSpec] = {
    "amplitude_m": ParamSpec(default=0.1, lower=-0.5, upper=0.5, unit="m"),
    "decay_z_over_r": ParamSpec(default=1.0, lower=0.05, upper=10.0, unit="-"),
}


def ge_bias_m(
    height_m: ArrayLike, rotor_radius_m: float, amplitude_m: float, decay_z_over_r: float
) -> FloatArray:
    """bias = -a exp(-z / (b R)) [m], R = 4 r, z >= 0 the height above the surface below.

    a > 0: the altimeter reads low near the ground (the pressurised air under the vehicle
    raises the barometric pressure), so the inner loop climbs; a < 0 reads high.
    """
    z = np.maximum(np.asarray(height_m, dtype=np.float64), 0.0)
    return -amplitude_m * np.exp(-z / (decay_z_over_r * RADIUS_SCALE * rotor_radius_m))


@EFFECTS.register("altimeter_ge_bias")
class AltimeterGeBias:
    """Deterministic altimeter bias vs height, -a exp(-z / (b R)); see ge_bias_m.

    Defaults: a = 0.1 m, b = 1 (Bebop 2: -0.021 m at 0.48 m, -0.1 m on the ground).
    """

    family: ClassVar[str] = "altimeter_ground_effect"
    parameters: ClassVar[dict[str, ParamSpec]] = PARAMETERS

    def __init__(self, geometry: RotorGeometry, **params: float) -> None:
        values = resolve_params("altimeter_ge_bias", self.parameters, params)
        self.amplitude_m = values["amplitude_m"]
        self.decay_z_over_r = values["decay_z_over_r"]
        self.rotor_radius_m = geometry.rotor_radius_m

    def bias_m(self, height_m: ArrayLike, rotor_wash: ArrayLike = 1.0) -> FloatArray:
        """Altimeter bias [m] (reported - true) at heights above the surface below [m], scaled
        by the rotor wash (thrust / weight [-], :attr:`AltimeterContext.rotor_wash`: no wash,
        no bias)."""
        bias = ge_bias_m(height_m, self.rotor_radius_m, self.amplitude_m, self.decay_z_over_r)
        return bias * np.maximum(np.asarray(rotor_wash, dtype=np.float64), 0.0)


@ALTIMETER_FAULTS.register("ge_bias")
class GeBiasFault:
    """The same bias as an altimeter fault plugin: delta = -a exp(-z / (b R)) w at ctx.height_m,
    w = ``ctx.rotor_wash`` (thrust / weight: no wash, no GE pressure bias)."""

    parameters: ClassVar[dict[str, ParamSpec]] = PARAMETERS

    def __init__(self, **params: float) -> None:
        values = resolve_params("ge_bias", self.parameters, params)
        self.amplitude_m = values["amplitude_m"]
        self.decay_z_over_r = values["decay_z_over_r"]

    def reset(self, rng: np.random.Generator) -> None:
        """Nothing to reset (deterministic)."""

    def delta(self, ctx: AltimeterContext) -> float:
        """Fault [m] at the sensor height above the surface below, scaled by the rotor wash."""
        bias = ge_bias_m(ctx.height_m, ctx.rotor_radius_m, self.amplitude_m, self.decay_z_over_r)
        return float(bias) * ctx.rotor_wash
