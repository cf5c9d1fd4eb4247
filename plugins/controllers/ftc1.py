"""FTC 1: the PD plus a residual term while a fault is flagged (thesis eqs. 5.27-5.28)."""

from __future__ import annotations

from plugins.base import AltitudeMeasurements, Detection, Reference
from plugins.controllers import CONTROLLERS
from plugins.controllers.pd import PD, check_gain, saturate


@CONTROLLERS.register("ftc1")
class FTC1:
    """u_p^f = u_p^n + k_a r2 while ``detection.fault`` (eq. 5.28), u_p^n otherwise [m/s].

    r2 ~ d/dt delta is the detector's ``delta_rate_m_s``. k_a is asymmetric: ka_pos when
    r2 > 0 (an upward fault growing, which makes the vehicle sink, so the correction pushes up),
    ka_neg otherwise. The thesis explains the asymmetry by the inner-loop integral holding a
    negative offset against the GE thrust, so positive commands act less than negative ones
    and need the larger gain; the author's ROS code keys the same choice on d/dt y_r > 0.
    Defaults: thesis simulation values (ka+ = 0.3, ka- = 0.1); 0 <= k_a <= 1.
    """

    def __init__(
        self,
        kp1: float = 1.0,
        kd1: float = 0.1,
        ka_pos: float = 0.3,
        ka_neg: float = 0.1,
        max_vz_m_s: float = 1.0,
    ) -> None:
        self.pd = PD(kp1=kp1, kd1=kd1, max_vz_m_s=max_vz_m_s)
        self.ka_pos = check_gain("ka_pos", ka_pos, upper=1.0)
        self.ka_neg = check_gain("ka_neg", ka_neg, upper=1.0)

    def reset(self) -> None:
        self.pd.reset()

    def update(self, meas: AltitudeMeasurements, ref: Reference, detection: Detection) -> float:
        u = self.pd.law(meas, ref)
        if detection.fault:
            r2 = detection.delta_rate_m_s
            u += (self.ka_pos if r2 > 0.0 else self.ka_neg) * r2
        return saturate(u, self.pd.max_vz_m_s)
