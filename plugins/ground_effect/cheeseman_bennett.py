"""Cheeseman-Bennett hover ground effect (thesis eq. 3.2)."""

from __future__ import annotations

from typing import ClassVar

from numpy.typing import ArrayLike

from plugins.base import FloatArray, ParamSpec, RotorGeometry, resolve_params
from plugins.ground_effect import GROUND_EFFECTS
from plugins.ground_effect.heights import clamped_heights, positive

MIN_Z_OVER_R = 0.5
"""The model holds for z/R > 0.5 (thesis 3.1.1); lower heights are clamped to z = 0.5 R,
where the ratio is 1 / (1 - 1/4) = 4/3."""


@GROUND_EFFECTS.register("cheeseman_bennett")
class CheesemanBennett:
    """Thesis eq. (3.2), constant power: T/T_inf = 1 / (1 - (R / (4 z))^2).

    R = radius_scale * rotor radius r (radius_scale 1 is the isolated rotor of eq. 3.2);
    z is the rotor hub height [m]. Heights below 0.5 R are clamped to 0.5 R (ratio 4/3).
    """

    parameters: ClassVar[dict[str, ParamSpec]] = {
        "radius_scale": ParamSpec(default=1.0, lower=0.25, upper=8.0, unit="-"),
    }

    def __init__(self, geometry: RotorGeometry, **params: float) -> None:
        scale = resolve_params(type(self).__name__, self.parameters, params)["radius_scale"]
        self.radius_m = scale * positive("rotor_radius_m", geometry.rotor_radius_m)

    def thrust_ratio(self, height_m: ArrayLike, airspeed_m_s: float = 0.0) -> FloatArray:
        """T_IGE / T_OGE per rotor for hub heights ``height_m`` [m]; airspeed is ignored."""
        z = clamped_heights(height_m, MIN_Z_OVER_R * self.radius_m)
        return 1.0 / (1.0 - (self.radius_m / (4.0 * z)) ** 2)
