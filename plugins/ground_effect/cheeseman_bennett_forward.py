"""Cheeseman-Bennett ground effect in forward flight (thesis eq. 3.4)."""

from __future__ import annotations

from typing import ClassVar

from numpy.typing import ArrayLike

from plugins.base import FloatArray, ParamSpec, RotorGeometry, resolve_params
from plugins.ground_effect import GROUND_EFFECTS
from plugins.ground_effect.cheeseman_bennett import MIN_Z_OVER_R
from plugins.ground_effect.heights import clamped_heights, positive
from plugins.ground_effect.induced_velocity import (
    AIR_DENSITY_KG_M3,
    BEBOP_HOVER_THRUST_N,
    forward_induced_velocity,
    hover_induced_velocity,
)


@GROUND_EFFECTS.register("cheeseman_bennett_forward")
class CheesemanBennettForward:
    """Thesis eq. (3.4): T/T_inf = 1 / (1 - (R / 4z)^2 / (1 + (mu / lambda)^2)).

    With a level rotor disk, mu / lambda = V cos(a) / (V sin(a) + v_i) = V / v_i, where v_i is
    the Glauert forward-flight induced velocity built from the hover induced velocity
    v_h = sqrt(T_h / (2 rho pi R^2)). ``hover_thrust_n`` is the thrust per rotor at hover
    (default: the 0.5 kg Bebop 2, m g / 4 = 1.226 N, v_h = 5.24 m/s with r = 0.0762 m).
    At V = 0 this is eq. (3.2). Heights below 0.5 R are clamped to 0.5 R.
    """

    parameters: ClassVar[dict[str, ParamSpec]] = {
        "radius_scale": ParamSpec(default=1.0, lower=0.25, upper=8.0, unit="-"),
    }

    def __init__(
        self,
        geometry: RotorGeometry,
        hover_thrust_n: float = BEBOP_HOVER_THRUST_N,
        air_density_kg_m3: float = AIR_DENSITY_KG_M3,
        **params: float,
    ) -> None:
        scale = resolve_params(type(self).__name__, self.parameters, params)["radius_scale"]
        self.radius_m = scale * positive("rotor_radius_m", geometry.rotor_radius_m)
        self.v_h_m_s = hover_induced_velocity(
            hover_thrust_n, geometry.rotor_radius_m, air_density_kg_m3
        )

    def thrust_ratio(self, height_m: ArrayLike, airspeed_m_s: float = 0.0) -> FloatArray:
        """T_IGE / T_OGE per rotor for hub heights ``height_m`` [m] at airspeed V [m/s]."""
        z = clamped_heights(height_m, MIN_Z_OVER_R * self.radius_m)
        speed = abs(float(airspeed_m_s))
        mu_over_lambda = speed / forward_induced_velocity(self.v_h_m_s, speed)
        return 1.0 / (1.0 - (self.radius_m / (4.0 * z)) ** 2 / (1.0 + mu_over_lambda**2))
