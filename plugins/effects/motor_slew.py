"""Motor slew-rate limit: a rotor's thrust can change only so fast (ESC and motor
acceleration limits; ArduPilot's SIM_Motor ``slew_max``, the firmware's MOT_SLEW_UP_TIME)."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from plugins.base import FloatArray, ParamSpec, RotorGeometry, resolve_params
from plugins.effects import EFFECTS
from plugins.ground_effect.induced_velocity import BEBOP_HOVER_THRUST_N


@EFFECTS.register("motor_slew")
class MotorSlew:
    """y follows u but moves by at most ``rate_per_s * hover_thrust_n`` per second.

    The rate is in hover thrusts per second, so that one value reads alike on a 0.5 kg and a
    3 kg vehicle; u and y are rotor thrusts [N] (any shape; ``hover_thrust_n`` per rotor,
    default Bebop 2). Unlike a first-order lag it leaves small, slow changes untouched and
    only clips fast, large ones. Stateful: reset(y0), then step(u, dt_s); ``limit`` runs a
    whole series by the same rule.
    """

    family: ClassVar[str] = "actuator_lag"
    parameters: ClassVar[dict[str, ParamSpec]] = {
        "rate_per_s": ParamSpec(default=5.0, lower=0.05, upper=50.0, unit="1/s"),
    }

    def __init__(
        self, geometry: RotorGeometry, hover_thrust_n: float = BEBOP_HOVER_THRUST_N, **params: float
    ) -> None:
        self.rate_per_s = resolve_params("motor_slew", self.parameters, params)["rate_per_s"]
        self.max_rate_n_s = self.rate_per_s * hover_thrust_n
        self._y: FloatArray | None = None

    def reset(self, y0: ArrayLike) -> None:
        """Start the output at ``y0`` [N]."""
        self._y = np.array(y0, dtype=np.float64)

    def step(self, u: ArrayLike, dt_s: float) -> FloatArray:
        """Advance by ``dt_s`` [s] >= 0 toward the command ``u`` [N]; return y [N]."""
        if self._y is None:
            raise RuntimeError("motor_slew: call reset(y0) before step()")
        if dt_s < 0.0:
            raise ValueError(f"motor_slew: dt_s must be >= 0, got {dt_s}")
        d = self.max_rate_n_s * dt_s
        self._y = np.clip(np.asarray(u, dtype=np.float64), self._y - d, self._y + d)
        y: FloatArray = self._y.copy()
        return y

    def limit(self, u: ArrayLike, dt_s: float) -> FloatArray:
        """The slew-limited series of a command series ``u`` [N] sampled every ``dt_s`` [s],
        starting at u[0] (what step() gives sample by sample)."""
        x = np.asarray(u, dtype=np.float64).tolist()
        d = self.max_rate_n_s * dt_s
        out = [0.0] * len(x)
        y = x[0] if x else 0.0
        for i, v in enumerate(x):
            y = v if y - d <= v <= y + d else (y + d if v > y else y - d)
            out[i] = y
        return np.asarray(out)
