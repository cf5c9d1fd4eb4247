"""Translational air drag on the airframe: linear and quadratic in airspeed."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from plugins.base import FloatArray, ParamSpec, RotorGeometry, resolve_params
from plugins.effects import EFFECTS


def _velocities(vel_world_m_s: ArrayLike) -> FloatArray:
    v = np.asarray(vel_world_m_s, dtype=np.float64)
    if v.shape[-1:] != (3,):
        raise ValueError(f"drag: velocity must have shape (..., 3), got {v.shape}")
    return v


@EFFECTS.register("linear_drag")
class LinearDrag:
    """F = -c v [N] (world frame, still air): rotor drag / induced drag, dominant at low speed.

    The fit bounds (both classes) are wide enough for 0.5-10 kg vehicles: ArduPilot SITL's
    3 kg quad at refSpd 2.5-4 m/s has 1.8-4.7 N s^2/m^2 of quadratic drag.
    """

    family: ClassVar[str] = "drag"
    parameters: ClassVar[dict[str, ParamSpec]] = {
        "coefficient": ParamSpec(default=0.1, lower=0.0, upper=20.0, unit="N s/m"),
    }

    def __init__(self, geometry: RotorGeometry, **params: float) -> None:
        self.coefficient = resolve_params("linear_drag", self.parameters, params)["coefficient"]

    def force_n(self, vel_world_m_s: ArrayLike) -> FloatArray:
        """Drag force [N], shape like the (..., 3) world velocity [m/s]."""
        return -self.coefficient * _velocities(vel_world_m_s)


@EFFECTS.register("quadratic_drag")
class QuadraticDrag:
    """F = -c |v| v [N] (world frame, still air): parasitic drag of the body at higher speed."""

    family: ClassVar[str] = "drag"
    parameters: ClassVar[dict[str, ParamSpec]] = {
        "coefficient": ParamSpec(default=0.05, lower=0.0, upper=10.0, unit="N s^2/m^2"),
    }

    def __init__(self, geometry: RotorGeometry, **params: float) -> None:
        self.coefficient = resolve_params("quadratic_drag", self.parameters, params)["coefficient"]

    def force_n(self, vel_world_m_s: ArrayLike) -> FloatArray:
        """Drag force [N], shape like the (..., 3) world velocity [m/s]."""
        v = _velocities(vel_world_m_s)
        force: FloatArray = -self.coefficient * np.linalg.norm(v, axis=-1, keepdims=True) * v
        return force
