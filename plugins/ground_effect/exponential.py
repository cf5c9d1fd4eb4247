"""Exponential (singularity-free) hover ground effect (thesis eq. 3.7)."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from plugins.base import FloatArray, ParamSpec, RotorGeometry, resolve_params
from plugins.ground_effect import GROUND_EFFECTS
from plugins.ground_effect.heights import clamped_heights, positive


@GROUND_EFFECTS.register("exponential")
class Exponential:
    """Thesis eq. (3.7): T/T_inf = C_a exp(-C_b z / R) + 1, R the rotor radius.

    Finite at the ground (1 + C_a), so only negative heights are clamped (to 0). The
    default C_a = 0.28, C_b = 1.435 reproduce eq. (3.2) at z/R = 1 and 2
    (C_a e^-C_b = 1/15, C_a e^-2C_b = 1/63); C_a, C_b depend on blade geometry: fit them.
    """

    parameters: ClassVar[dict[str, ParamSpec]] = {
        "c_a": ParamSpec(default=0.28, lower=0.0, upper=2.0, unit="-"),
        "c_b": ParamSpec(default=1.435, lower=0.1, upper=10.0, unit="-"),
    }

    def __init__(self, geometry: RotorGeometry, **params: float) -> None:
        self.radius_m = positive("rotor_radius_m", geometry.rotor_radius_m)
        values = resolve_params("Exponential", self.parameters, params)
        self.c_a, self.c_b = values["c_a"], values["c_b"]

    def thrust_ratio(self, height_m: ArrayLike, airspeed_m_s: float = 0.0) -> FloatArray:
        """T_IGE / T_OGE per rotor for hub heights ``height_m`` [m]; airspeed is ignored."""
        z = clamped_heights(height_m, 0.0)
        return self.c_a * np.exp(-self.c_b * z / self.radius_m) + 1.0
