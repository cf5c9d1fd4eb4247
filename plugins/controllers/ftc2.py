"""FTC 2: sliding-mode law while a fault is flagged (thesis eqs. 5.29-5.31)."""

from __future__ import annotations

from plugins.base import AltitudeMeasurements, Detection, Reference
from plugins.controllers import CONTROLLERS
from plugins.controllers.pd import PD, check_gain, saturate


def _sign(x: float) -> float:
    return (x > 0.0) - (x < 0.0)


@CONTROLLERS.register("ftc2")
class FTC2:
    """While ``detection.fault``: u_p^f = zddot_ref + k_e e_dot + k_s sign(s), s = e_dot + k_e e
    (eqs. 5.30-5.31, e = z_ref - y_v); otherwise the PD u_p^n (eq. 5.22) [m/s].

    The PD's vision-rate state is updated at every step so that switching back is smooth.
    Defaults: thesis simulation values (k_e = 1.7, k_s = 0.01).
    """

    def __init__(
        self,
        kp1: float = 1.0,
        kd1: float = 0.1,
        ke: float = 1.7,
        ks: float = 0.01,
        max_vz_m_s: float = 1.0,
    ) -> None:
        self.pd = PD(kp1=kp1, kd1=kd1, max_vz_m_s=max_vz_m_s)
        self.ke = check_gain("ke", ke, lower=1e-9)
        self.ks = check_gain("ks", ks, lower=1e-9)

    def reset(self) -> None:
        self.pd.reset()

    def update(self, meas: AltitudeMeasurements, ref: Reference, detection: Detection) -> float:
        u = self.pd.law(meas, ref)
        if detection.fault:
            e, e_dot = self.pd.error.e_m, self.pd.error.e_dot_m_s
            s = e_dot + self.ke * e
            u = ref.az_m_s2 + self.ke * e_dot + self.ks * _sign(s)
        return saturate(u, self.pd.max_vz_m_s)
