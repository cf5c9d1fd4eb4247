"""FTC 1: the PD plus a residual term while a fault is flagged (thesis eqs. 5.27-5.28)."""

from __future__ import annotations

from typing import Literal

from plugins.base import AltitudeMeasurements, Detection, Reference
from plugins.controllers import CONTROLLERS
from plugins.controllers.pd import PD, check_gain, saturate

Asymmetry = Literal["fault", "rate"]
ASYMMETRIES: tuple[Asymmetry, ...] = ("fault", "rate")


@CONTROLLERS.register("ftc1")
class FTC1:
    """u_p^f = u_p^n + k_a r2 while ``detection.fault`` (eq. 5.28), u_p^n otherwise [m/s].

    r2 ~ d/dt delta is the detector's ``delta_rate_m_s`` (eq. 5.27). k_a "could take
    different values for positive and negative disturbances" (5.2.2); ``asymmetry`` says
    which sign picks ka_pos (ka_neg otherwise):

    - "fault" (default): the sign of the estimated fault delta (``detection.delta_m``, r1 =
      y_r - y_v for the residual detector). A whole upward fault episode, its growth and its
      removal alike, is compensated with ka_pos, a downward one with ka_neg.
    - "rate": the sign of r2 itself, as the author's ROS node does (it keys on d/dt y_r > 0):
      the start of an upward fault step is compensated with ka_pos, its end with ka_neg.

    Which one the thesis means: the sentence fits both ("disturbance" is the fault delta in
    5.2.3's upward/downward faults, but the inner-loop disturbance of eq. 5.24 is d/dt delta),
    and its justification of the asymmetry (positive outer-loop commands act less, 5.2.3) is
    about the sign of k_a r2, which, with the ROS node, points to "rate" as the author's.
    On the thesis's own simulated faults only "fault" lets FTC 1 beat the PD (Table 5.4);
    the two coincide for constant faults. "fault" is the default; both are reported.
    Defaults: thesis simulation values (ka+ = 0.3, ka- = 0.1); 0 <= k_a <= 1.
    """

    def __init__(
        self,
        kp1: float = 1.0,
        kd1: float = 0.1,
        ka_pos: float = 0.3,
        ka_neg: float = 0.1,
        max_vz_m_s: float = 1.0,
        asymmetry: Asymmetry = "fault",
    ) -> None:
        self.pd = PD(kp1=kp1, kd1=kd1, max_vz_m_s=max_vz_m_s)
        self.ka_pos = check_gain("ka_pos", ka_pos, upper=1.0)
        self.ka_neg = check_gain("ka_neg", ka_neg, upper=1.0)
        if asymmetry not in ASYMMETRIES:
            raise ValueError(f"asymmetry must be one of {ASYMMETRIES}, got {asymmetry!r}")
        self.asymmetry: Asymmetry = asymmetry

    def reset(self) -> None:
        self.pd.reset()

    def gain(self, detection: Detection) -> float:
        """k_a for this detection: ka_pos when the keyed quantity is > 0, else ka_neg."""
        key = detection.delta_m if self.asymmetry == "fault" else detection.delta_rate_m_s
        return self.ka_pos if key > 0.0 else self.ka_neg

    def update(self, meas: AltitudeMeasurements, ref: Reference, detection: Detection) -> float:
        u = self.pd.law(meas, ref)
        if detection.fault:
            u += self.gain(detection) * detection.delta_rate_m_s
        return saturate(u, self.pd.max_vz_m_s)
