"""Hayden's hover ground effect (thesis eq. 3.3), converted to a thrust ratio."""

from __future__ import annotations

from typing import ClassVar

from numpy.typing import ArrayLike

from plugins.base import FloatArray, ParamSpec, RotorGeometry, resolve_params
from plugins.ground_effect import GROUND_EFFECTS
from plugins.ground_effect.cheeseman_bennett import MIN_Z_OVER_R
from plugins.ground_effect.heights import clamped_heights, positive

HAYDEN_A = 0.9926
HAYDEN_B = 0.0379


@GROUND_EFFECTS.register("hayden")
class Hayden:
    """Thesis eq. (3.3): k_G = 1 / (A + B (2R / z)^2), A = 0.9926, B = 0.0379.

    k_G scales the induced power at constant thrust: P_i = k_G T^(3/2) / sqrt(2 rho A_disk).
    At constant power (the convention of eq. 3.2) k_G T^(3/2) = T_inf^(3/2), hence
    T/T_inf = k_G^(-2/3). (The thesis's T/T_inf = v_i,inf / v_i holds too, but v_i / v_i,inf
    equals k_G only at equal thrust.) Hayden's fit tends to k_G = 1/A = 1.0074 far away; we
    divide by that limit so T_inf is the far-field thrust like every other model:
    T/T_inf = (1 + (B/A) (2R / z)^2)^(2/3), a 0.5 % rescale of the raw fit.
    Heights below 0.5 R are clamped to 0.5 R (ratio 1.374), as for eq. (3.2).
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
        return (1.0 + (HAYDEN_B / HAYDEN_A) * (2.0 * self.radius_m / z) ** 2) ** (2.0 / 3.0)
