"""Sanchez-Cuevas multirotor ground effect, image sources of all rotors (thesis eq. 3.13)."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from plugins.base import FloatArray, ParamSpec, RotorGeometry, resolve_params
from plugins.ground_effect import GROUND_EFFECTS
from plugins.ground_effect.cheeseman_bennett import MIN_Z_OVER_R
from plugins.ground_effect.heights import clamped_heights, positive

MIN_DENOMINATOR = 0.1
"""Safety floor of the bracket of eq. (3.13) (ratio <= 10) for extreme k_b or geometry;
with the Bebop 2 geometry and k_b <= 10 the bracket stays above 0.43 for z >= 0.5 R."""


@GROUND_EFFECTS.register("sanchez_cuevas")
class SanchezCuevas:
    """Thesis eq. (3.13), per rotor at hub height z (R rotor radius):

    T/T_inf = 1 / (1 - (R/4z)^2 - R^2 z / sqrt((d^2 + 4z^2)^3)
                   - (R^2/2) z / sqrt((2d^2 + 4z^2)^3) - 2 R^2 z / sqrt((b^2 + 4z^2)^3) k_b)

    d adjacent-rotor spacing, b diagonal spacing (from RotorGeometry), k_b the empirical
    body-lift coefficient (default 2.0 is an order-of-magnitude choice, not a measured
    Bebop value: fit it). Heights below 0.5 R are clamped to 0.5 R, as for eq. (3.2).
    """

    parameters: ClassVar[dict[str, ParamSpec]] = {
        "k_b": ParamSpec(default=2.0, lower=0.0, upper=10.0, unit="-"),
    }

    def __init__(self, geometry: RotorGeometry, **params: float) -> None:
        self.radius_m = positive("rotor_radius_m", geometry.rotor_radius_m)
        self.d_m = positive("adjacent rotor spacing", geometry.adjacent_spacing_m)
        self.b_m = positive("diagonal rotor spacing", geometry.diagonal_spacing_m)
        self.k_b = resolve_params("SanchezCuevas", self.parameters, params)["k_b"]

    def thrust_ratio(self, height_m: ArrayLike, airspeed_m_s: float = 0.0) -> FloatArray:
        """T_IGE / T_OGE per rotor for hub heights ``height_m`` [m]; airspeed is ignored."""
        r, d, b = self.radius_m, self.d_m, self.b_m
        z = clamped_heights(height_m, MIN_Z_OVER_R * r)
        four_z2 = 4.0 * z * z
        bracket = (
            1.0
            - (r / (4.0 * z)) ** 2
            - r * r * z / (d * d + four_z2) ** 1.5
            - 0.5 * r * r * z / (2.0 * d * d + four_z2) ** 1.5
            - 2.0 * r * r * z / (b * b + four_z2) ** 1.5 * self.k_b
        )
        return 1.0 / np.maximum(bracket, MIN_DENOMINATOR)
