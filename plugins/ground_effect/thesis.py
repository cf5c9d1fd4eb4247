"""The hover ground effect the thesis simulates (eq. 5.36)."""

from __future__ import annotations

from typing import ClassVar

from plugins.base import ParamSpec
from plugins.ground_effect import GROUND_EFFECTS
from plugins.ground_effect.cheeseman_bennett import CheesemanBennett


@GROUND_EFFECTS.register("thesis")
class ThesisGroundEffect(CheesemanBennett):
    """Thesis eq. (5.36): T_IGE/T_OGE = 1 / (1 - R^2 / (16 z^2)) with R = 4 r.

    This is eq. (3.2) with an effective radius of four propeller radii (the whole vehicle
    acting as one rotor); for the Bebop 2, r = 0.0762 m, R = 0.3048 m. Heights below
    0.5 R = 0.1524 m are clamped there (ratio 4/3), as in eq. (3.2).
    """

    parameters: ClassVar[dict[str, ParamSpec]] = {
        "radius_scale": ParamSpec(default=4.0, lower=1.0, upper=8.0, unit="-"),
    }
