"""Multi-controller structure: PD plus a switched integral-like controller (thesis 5.1, Alg. 1)."""

from __future__ import annotations

from plugins.base import AltitudeMeasurements, Detection, Reference
from plugins.controllers import CONTROLLERS
from plugins.controllers.pd import PD, check_gain, saturate


@CONTROLLERS.register("multi")
class MultiController:
    """Thesis Algorithm 1 with Table 5.2 parameters; u1 is the PD (eq. 5.22) [m/s].

    Defaults: Table 5.2 (ul1 = 0.1, ul2 = 0, vl = 0, dvl = 0.06, k1 = 0.5, k2 = 0.12,
    k3 = -0.12), windup limit +-0.5 and the z gains of eq. (5.3), PD_{0.5, 0.02}.

    One step, as listed: if |u1| <= ul2 and |v| <= vl ("zero"), or |u1| >= ul1 (not yet
    near the reference), the output is u1 and nothing else changes (the flags survive).
    Otherwise, when the vehicle moves against u1 (u1 > ul2 while v < vl, or the mirror
    u1 < -ul2 while v > -vl) u2 acts: on entry u2 = e_dot, afterwards u2 += k_i e_dot
    (eq. 5.1) with k1 while the vehicle still accelerates the wrong way, k2 when its
    velocity change exceeds dvl the commanded way, k3 (< 0) otherwise; u2 is clipped to
    +-u2_limit and is the output. Once the vehicle moves the commanded way the output
    u(k-1) is held ("the output is held constant", 5.1.2; the listing leaves u(k)
    unassigned) until u1 crosses ul2, which hands control back to u1 and clears the flag.
    e_dot = zdot_ref - v with v the vertical speed y_i.

    Reading of the listing: the mirror branch is the sign mirror of the first (the listing
    prints "u1 < ul2, v > vl, dv < dvl", which equals the mirror for Table 5.2's ul2 = vl = 0
    except dv < -dvl), and so is its release test (u1 >= -ul2).
    """

    def __init__(
        self,
        kp1: float = 0.5,
        kd1: float = 0.02,
        ul1: float = 0.1,
        ul2: float = 0.0,
        vl: float = 0.0,
        dvl: float = 0.06,
        k1: float = 0.5,
        k2: float = 0.12,
        k3: float = -0.12,
        u2_limit: float = 0.5,
        max_vz_m_s: float = 1.0,
    ) -> None:
        self.pd = PD(kp1=kp1, kd1=kd1, max_vz_m_s=max_vz_m_s)
        self.ul1 = check_gain("ul1", ul1)
        self.ul2 = check_gain("ul2", ul2)
        self.vl = check_gain("vl", vl)
        self.dvl = check_gain("dvl", dvl)
        self.k1, self.k2, self.k3 = float(k1), float(k2), float(k3)
        if not (self.k1 > self.k2 > 0.0 and self.k3 < 0.0):
            raise ValueError(f"need k1 > k2 > 0 and k3 < 0, got {k1}, {k2}, {k3}")
        self.u2_limit = check_gain("u2_limit", u2_limit, lower=1e-9)
        self.reset()

    def reset(self) -> None:
        self.pd.reset()
        self.u = 0.0
        self.u2 = 0.0
        self.flag_pos = False
        self.flag_neg = False
        self.u2_active = False
        self._v_prev: float | None = None

    def update(self, meas: AltitudeMeasurements, ref: Reference, detection: Detection) -> float:
        u1 = self.pd.law(meas, ref)
        v = meas.y_i_m_s
        dv = 0.0 if self._v_prev is None else v - self._v_prev
        self._v_prev = v
        self.u = self._switch(u1, v, dv, ref.vz_m_s - v)
        return saturate(self.u, self.pd.max_vz_m_s)

    def _integrate(self, entering: bool, gain: float, e_dot: float) -> float:
        self.u2 = e_dot if entering else self.u2 + gain * e_dot
        self.u2 = saturate(self.u2, self.u2_limit)
        return self.u2

    def _switch(self, u1: float, v: float, dv: float, e_dot: float) -> float:
        """One step of Algorithm 1 -> u(k); ``u2_active`` says whether it is not u1."""
        self.u2_active = True
        zero_cond = abs(u1) <= self.ul2 and abs(v) <= self.vl
        reach_cond = abs(u1) < self.ul1
        if zero_cond or not reach_cond:
            self.u2_active = False
            return u1
        if u1 > self.ul2 and v < self.vl:
            entering, self.flag_pos = not self.flag_pos, True
            gain = self.k1 if dv < 0.0 else self.k2 if dv > self.dvl else self.k3
            return self._integrate(entering, gain, e_dot)
        if u1 < -self.ul2 and v > -self.vl:
            entering, self.flag_neg = not self.flag_neg, True
            gain = self.k1 if dv > 0.0 else self.k2 if dv < -self.dvl else self.k3
            return self._integrate(entering, gain, e_dot)
        if self.flag_pos:
            if u1 <= self.ul2:
                self.flag_pos = self.u2_active = False
                return u1
            return self.u
        if self.flag_neg:
            if u1 >= -self.ul2:
                self.flag_neg = self.u2_active = False
                return u1
            return self.u
        self.u2_active = False
        return u1
