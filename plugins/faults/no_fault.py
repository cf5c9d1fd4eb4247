"""No altimeter fault: y_r = z."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from plugins.base import AltimeterContext, ParamSpec
from plugins.faults import ALTIMETER_FAULTS


@ALTIMETER_FAULTS.register("none")
class NoFault:
    """delta = 0 (a faultless altimeter, the baseline)."""

    parameters: ClassVar[dict[str, ParamSpec]] = {}

    def reset(self, rng: np.random.Generator) -> None:
        """Nothing to reset."""

    def delta(self, ctx: AltimeterContext) -> float:
        """Always 0 m."""
        return 0.0
