"""No ground effect: the thrust ratio is 1 at every height."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from plugins.base import FloatArray, ParamSpec, RotorGeometry, resolve_params
from plugins.ground_effect import GROUND_EFFECTS
from plugins.ground_effect.heights import clamped_heights


@GROUND_EFFECTS.register("none")
class NoGroundEffect:
    """T_IGE / T_OGE = 1 (a vehicle far from every surface, or a baseline)."""

    parameters: ClassVar[dict[str, ParamSpec]] = {}

    def __init__(self, geometry: RotorGeometry, **params: float) -> None:
        resolve_params("NoGroundEffect", self.parameters, params)  # rejects any parameter
        self.geometry = geometry

    def thrust_ratio(self, height_m: ArrayLike, airspeed_m_s: float = 0.0) -> FloatArray:
        """Ones shaped like ``height_m``."""
        return np.ones_like(clamped_heights(height_m, 0.0))
