"""Weighted-residual altimeter fault detector (thesis eqs. 5.18-5.20)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from plugins.base import AltitudeMeasurements, Detection
from plugins.detectors import DETECTORS
from plugins.detectors.sampled_rate import SampledRate


def weight_matrix(w: Sequence[float] | Sequence[Sequence[float]]) -> np.ndarray:
    """W of eq. (5.19) from its diagonal (2 values) or the full 2x2 matrix; must be SPD."""
    arr = np.asarray(w, dtype=np.float64)
    if arr.shape == (2,):
        arr = np.diag(arr)
    if arr.shape != (2, 2):
        raise ValueError(f"W must be 2 diagonal values or a 2x2 matrix, got shape {arr.shape}")
    if not np.allclose(arr, arr.T) or np.any(np.linalg.eigvalsh(arr) <= 0.0):
        raise ValueError(f"W must be symmetric positive definite, got {arr.tolist()}")
    return arr


class Residual:
    """r = [y_r - y_v, d/dt y_r - y_i] (eq. 5.18) [m, m/s].

    d/dt y_r is taken over the real interval between two new altimeter samples (``t_r_s``)
    and held in between, so a y_r published every 0.2 s gives a rate, not spikes.
    """

    def __init__(self) -> None:
        self._altimeter_rate = SampledRate()

    def reset(self) -> None:
        self._altimeter_rate.reset()

    def update(self, meas: AltitudeMeasurements) -> tuple[float, float]:
        t_r = meas.t_s if meas.t_r_s is None else meas.t_r_s
        rate = self._altimeter_rate.update(t_r, meas.y_r_m)
        return meas.y_r_m - meas.y_v_m, rate - meas.y_i_m_s


@DETECTORS.register("residual")
class ResidualDetector:
    """J = sqrt(r' W r) (eq. 5.19); fault when J > J_th (eq. 5.20).

    Defaults are the thesis simulation values W = diag(2, 0.5), J_th = 0.2. The estimated
    bias is r1 and its rate r2 (what FTC 1 adds, eq. 5.27).
    """

    def __init__(
        self, w: Sequence[float] | Sequence[Sequence[float]] = (2.0, 0.5), j_th: float = 0.2
    ) -> None:
        self.w = weight_matrix(w)
        self._w11, self._w12, self._w22 = (
            float(self.w[0, 0]),
            float(self.w[0, 1]),
            float(self.w[1, 1]),
        )
        self.j_th = float(j_th)
        if not self.j_th > 0.0:
            raise ValueError(f"j_th must be > 0, got {j_th}")
        self.residual = Residual()

    def reset(self) -> None:
        self.residual.reset()

    def update(self, meas: AltitudeMeasurements) -> Detection:
        r1, r2 = self.residual.update(meas)
        j = math.sqrt(self._w11 * r1 * r1 + 2.0 * self._w12 * r1 * r2 + self._w22 * r2 * r2)
        return Detection(fault=j > self.j_th, j=j, residual=(r1, r2), delta_m=r1, delta_rate_m_s=r2)
