"""Thrust-scale drift: the same command gives less thrust as the battery sags."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from plugins.base import FloatArray, ParamSpec, RotorGeometry, resolve_params
from plugins.effects import EFFECTS


@EFFECTS.register("thrust_drift")
class ThrustDrift:
    """scale(t) = max(1 - rate_per_s * t, min_scale): multiply every rotor's thrust by it.

    t [s] from the start of the flight. The default 1e-4 /s is 3 % over a 5 min flight.
    """

    family: ClassVar[str] = "thrust_scale_drift"
    parameters: ClassVar[dict[str, ParamSpec]] = {
        "rate_per_s": ParamSpec(default=1e-4, lower=-1e-2, upper=1e-2, unit="1/s"),
    }
    min_scale: ClassVar[float] = 0.5

    def __init__(self, geometry: RotorGeometry, **params: float) -> None:
        self.rate_per_s = resolve_params("thrust_drift", self.parameters, params)["rate_per_s"]

    def scale(self, t_s: ArrayLike) -> FloatArray:
        """Thrust multiplier [-] at time(s) ``t_s`` [s] (before t = 0 it is 1)."""
        t = np.maximum(np.asarray(t_s, dtype=np.float64), 0.0)
        return np.maximum(1.0 - self.rate_per_s * t, self.min_scale)
