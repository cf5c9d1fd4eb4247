"""Range-sensor altitude jump over a raised surface such as a table (thesis 6.3)."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from plugins.base import AltimeterContext, FloatArray, ParamSpec, resolve_params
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

    def delta_series(self, t_s: FloatArray, surface_m: FloatArray) -> FloatArray:
        """``delta`` at each of the increasing times ``t_s`` [s] over the surfaces ``surface_m``
        [m], as the same calls in turn would give (and leaving the same state), computed per
        run of constant surface at once."""
        t = np.asarray(t_s, dtype=np.float64)
        target = -self.range_weight * np.asarray(surface_m, dtype=np.float64)
        if len(t) == 0:
            return np.zeros(0)
        if np.any(np.diff(t) < 0.0) or (self._t_s is not None and t[0] < self._t_s):
            raise ValueError("range_surface_jump: time went backwards")
        if self.settle_s == 0.0:
            out = target.copy()
        else:
            out = np.empty(len(t))
            edges = np.flatnonzero(np.diff(target)) + 1
            t_prev, d_prev = (t[0], target[0]) if self._t_s is None else (self._t_s, self._delta_m)
            for a, b in zip((0, *edges), (*edges, len(t)), strict=True):
                decay = np.exp(-(t[a:b] - t_prev) / self.settle_s)
                out[a:b] = target[a] + (d_prev - target[a]) * decay
                t_prev, d_prev = t[b - 1], out[b - 1]
        self._t_s, self._delta_m = float(t[-1]), float(out[-1])
        return out
