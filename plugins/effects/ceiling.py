"""Ceiling effect: thrust rises when a rotor gets close to a surface above it (thesis 3.4)."""

from __future__ import annotations

from typing import ClassVar

from numpy.typing import ArrayLike

from plugins.base import FloatArray, ParamSpec, RotorGeometry, resolve_params
from plugins.effects import EFFECTS
from plugins.ground_effect.cheeseman_bennett import CheesemanBennett


@EFFECTS.register("ceiling")
class CeilingEffect:
    """Wang et al. (thesis 3.4): eq. (3.2) with the 4 replaced by a fitted coefficient c,

    T/T_inf = 1 / (1 - (R / (c z))^2), z the clearance from rotor to ceiling, R the rotor
    radius. This is eq. (3.2) with an effective radius 4 R / c, so clearances below 2 R / c
    are clamped there (ratio 4/3). The default c = 3 leaves 2.9 % more thrust at z/R = 2,
    where the thesis notes the effect still exists; fit c to data.
    """

    family: ClassVar[str] = "ceiling_effect"
    parameters: ClassVar[dict[str, ParamSpec]] = {
        "coefficient": ParamSpec(default=3.0, lower=1.0, upper=8.0, unit="-"),
    }

    def __init__(self, geometry: RotorGeometry, **params: float) -> None:
        self.coefficient = resolve_params("ceiling", self.parameters, params)["coefficient"]
        self._model = CheesemanBennett(geometry, radius_scale=4.0 / self.coefficient)

    def thrust_ratio(self, clearance_m: ArrayLike, airspeed_m_s: float = 0.0) -> FloatArray:
        """T / T_inf per rotor for rotor-to-ceiling clearances [m] (inf: no ceiling)."""
        return self._model.thrust_ratio(clearance_m)
