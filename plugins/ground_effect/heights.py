"""Input handling shared by the ground-effect models: heights as a float array, clamped."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from plugins.base import FloatArray


def clamped_heights(height_m: ArrayLike, min_height_m: float) -> FloatArray:
    """Heights [m] as float64, raised to ``min_height_m`` (below a model's validity limit).

    NaN is rejected (a NaN height is a caller bug, not a place); +inf means "far away".
    """
    z = np.asarray(height_m, dtype=np.float64)
    if np.isnan(z).any():
        raise ValueError("ground-effect height is NaN")
    return np.maximum(z, min_height_m)


def positive(name: str, value: float) -> float:
    """``value`` as float, or a ValueError naming the parameter if it is not > 0."""
    value = float(value)
    if not value > 0.0:
        raise ValueError(f"{name} must be > 0, got {value}")
    return value
