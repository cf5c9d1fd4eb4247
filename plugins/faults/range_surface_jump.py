"""Range-sensor altitude jump over a raised surface such as a table (thesis 6.3)."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from plugins.base import AltimeterContext, ParamSpec, resolve_params
from plugins.faults import ALTIMETER_FAULTS


@ALTIMETER_FAULTS.register("range_surface_jump")
class RangeSurfaceJump:
    """delta = -range_weight * surface_m: the fused altitude drops by the surface height.

    The autopilot fuses the downward range sensor (weight ``range_weight``, as
    ``altimeter.range_weight`` in config.yaml) with the barometer, so over a table of
    height h the reported altitude is z - w h (thesis 6.3: flying at 1.5 m over a 1 m table,
    the measured altitude reads 0.5 m and the vehicle climbs 1 m). With ``settle_s`` > 0
    the fault follows the step with a first-order lag of that time constant (the
    estimator settling), integrated exactly over the real time between calls.
    """

    parameters: ClassVar[dict[str, ParamSpec]] = {
        "range_weight": ParamSpec(default=0.9, lower=0.0, upper=1.0, unit="-"),
        "settle_s": ParamSpec(default=0.0, lower=0.0, upper=5.0, unit="s"),
    }

    def __init__(self, **params: float) -> None:
        values = resolve_params("range_surface_jump", self.parameters, params)
        self.range_weight = values["range_weight"]
        self.settle_s = values["settle_s"]
        self._t_s: float | None = None
        self._delta_m = 0.0

    def reset(self, rng: np.random.Generator) -> None:
        """Forget the filter state (the model is deterministic; ``rng`` is unused)."""
        self._t_s = None
        self._delta_m = 0.0

    def delta(self, ctx: AltimeterContext) -> float:
        """Fault [m] at ``ctx.t_s`` for the surface of height ``ctx.surface_m`` below."""
        target = -self.range_weight * ctx.surface_m
        if self._t_s is None or self.settle_s == 0.0:
            self._delta_m = target
        else:
            dt = ctx.t_s - self._t_s
            if dt < 0.0:
                raise ValueError(f"range_surface_jump: time went backwards ({ctx.t_s})")
            self._delta_m = target + (self._delta_m - target) * math.exp(-dt / self.settle_s)
        self._t_s = ctx.t_s
        return self._delta_m
