"""First-order actuator lag: what the motors deliver trails what was commanded."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from plugins.base import FloatArray, ParamSpec, RotorGeometry, resolve_params
from plugins.effects import EFFECTS


@EFFECTS.register("actuator_lag")
class ActuatorLag:
    """y' = (u - y) / tau_s, stepped exactly: y += (u - y) (1 - exp(-dt / tau)).

    u and y are any same-shape arrays (e.g. 4 rotor thrusts [N] or a collective command);
    tau_s = 0 passes u through. Stateful: reset(y0) before use, then step(u, dt_s).
    """

    family: ClassVar[str] = "actuator_lag"
    parameters: ClassVar[dict[str, ParamSpec]] = {
        "tau_s": ParamSpec(default=0.05, lower=0.0, upper=1.0, unit="s"),
    }

    def __init__(self, geometry: RotorGeometry, **params: float) -> None:
        self.tau_s = resolve_params("actuator_lag", self.parameters, params)["tau_s"]
        self._y: FloatArray | None = None

    def reset(self, y0: ArrayLike) -> None:
        """Start the output at ``y0`` (the value before the first command)."""
        self._y = np.array(y0, dtype=np.float64)

    def step(self, u: ArrayLike, dt_s: float) -> FloatArray:
        """Advance by ``dt_s`` [s] >= 0 under the command ``u`` held constant; return y."""
        if self._y is None:
            raise RuntimeError("actuator_lag: call reset(y0) before step()")
        if dt_s < 0.0:
            raise ValueError(f"actuator_lag: dt_s must be >= 0, got {dt_s}")
        u = np.asarray(u, dtype=np.float64)
        alpha = 1.0 if self.tau_s == 0.0 else -math.expm1(-dt_s / self.tau_s)
        self._y = self._y + (u - self._y) * alpha
        y: FloatArray = self._y.copy()
        return y
