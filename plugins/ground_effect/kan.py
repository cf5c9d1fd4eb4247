"""Kan et al. data-driven quadrotor ground effect, low/medium speed (thesis eq. 3.15a)."""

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
    hover_induced_velocity,
)


@GROUND_EFFECTS.register("kan")
class Kan:
    """Thesis eq. (3.15a): T/T_h = 1 - (3R / 25z) / (1 + (3/50) (V / v_h)^3).

    T/T_h is the thrust (command) needed to hover relative to the out-of-ground hover
    thrust; it drops below 1 near the ground. The thrust gained at a fixed command is its
    inverse, so T_IGE/T_OGE = 1 / (T/T_h). v_h = sqrt(T_h / (2 rho pi R^2)) with
    ``hover_thrust_n`` = T_h per rotor (default Bebop 2, m g / 4 = 1.226 N). ``gain`` scales
    the 3/25 coefficient (1 = the published fit). Heights below 0.5 R are clamped to 0.5 R.
    """

    parameters: ClassVar[dict[str, ParamSpec]] = {
        "gain": ParamSpec(default=1.0, lower=0.0, upper=3.0, unit="-"),
    }

    def __init__(
        self,
        geometry: RotorGeometry,
        hover_thrust_n: float = BEBOP_HOVER_THRUST_N,
        air_density_kg_m3: float = AIR_DENSITY_KG_M3,
        **params: float,
    ) -> None:
        self.radius_m = positive("rotor_radius_m", geometry.rotor_radius_m)
        # the upper bound 3 keeps 1 - drop >= 0.28 at z = 0.5 R
        self.gain = resolve_params("Kan", self.parameters, params)["gain"]
        self.v_h_m_s = hover_induced_velocity(hover_thrust_n, self.radius_m, air_density_kg_m3)

    def thrust_ratio(self, height_m: ArrayLike, airspeed_m_s: float = 0.0) -> FloatArray:
        """T_IGE / T_OGE per rotor for hub heights ``height_m`` [m] at airspeed V [m/s]."""
        z = clamped_heights(height_m, MIN_Z_OVER_R * self.radius_m)
        speed_ratio = abs(float(airspeed_m_s)) / self.v_h_m_s
        drop = self.gain * 3.0 * self.radius_m / (25.0 * z) / (1.0 + 0.06 * speed_ratio**3)
        return 1.0 / (1.0 - drop)
