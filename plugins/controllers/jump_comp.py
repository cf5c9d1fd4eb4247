"""Laws of the table pass (thesis 6.3): the altimeter's range sensor jumps by the table height
when the surface below changes, and the inner loop obeys the jump.

- ``jump_comp``: the PD of eq. (5.22) on y_v plus :class:`JumpCompensation` of the estimated
  fault r1 = y_r - y_v (``detection.delta_m``) while the detector flags a fault (FTC 1 with
  k_a = 1, eq. 5.28, spread under a rate limit instead of clipped).
- ``altimeter_pd``: the same PD on the autopilot's own altitude y_r (no vision): what the
  autopilot's altitude hold does, the uncorrected baseline that climbs by the table height.
"""

from __future__ import annotations

import dataclasses

from plugins.base import AltitudeMeasurements, Detection, Reference
from plugins.controllers import CONTROLLERS
from plugins.controllers.pd import PD, check_gain


class JumpCompensation:
    """The change of r1 [m] since the gate came on, injected at most ``max_rate_m_s``: the
    inner loop tracks y_r, so shifting the integrated velocity reference by the jump keeps the
    true height. While the gate is off the injected total is held and the baseline follows r1,
    except for a release: when r1 comes back towards its baseline (the surface below drops
    back, e.g. leaving the table, where r1 near 0 lets the gate fall mid-way), the injected
    total keeps following r1 back towards zero while that moves the vehicle towards its
    reference (``error_m`` = z_ref - y_v of the same sign as the release), so the part of
    the jump the inner loop never acted on (its saturation) is not released as an overshoot."""

    def __init__(self, max_rate_m_s: float = 0.8) -> None:
        self.max_rate_m_s = check_gain("max_rate_m_s", max_rate_m_s, lower=1e-9)
        self.reset()

    def reset(self) -> None:
        self.injected_m = 0.0
        self._baseline: float | None = None

    def update(self, r1_m: float, gate: bool, dt_s: float, error_m: float = 0.0) -> float:
        """Velocity to add [m/s] for an outer tick of ``dt_s`` [s]; ``error_m`` = z_ref - y_v
        [m] decides whether a release may go on."""
        if self._baseline is None or dt_s <= 0.0:
            self._baseline = r1_m - self.injected_m
            return 0.0
        target = r1_m - self._baseline
        if not gate:
            if target * self.injected_m < 0.0:
                target = 0.0  # r1 went past its baseline: release all, inject nothing new
            releasing = abs(target) < abs(self.injected_m)
            if not releasing or (target - self.injected_m) * error_m <= 0.0:
                self._baseline = r1_m - self.injected_m
                return 0.0
        want = target - self.injected_m
        step = max(-self.max_rate_m_s * dt_s, min(self.max_rate_m_s * dt_s, want))
        self.injected_m += step
        return step / dt_s


@CONTROLLERS.register("jump_comp")
class JumpCompensatedPD:
    """v_ref = c + PD(y_v) (eq. 5.22) [m/s], with c the jump compensation: c first, at most
    ``max_rate_m_s``, then the PD within what is left of +-``max_vz_m_s``. The sum must stay
    within the vehicle's own velocity limit (``inner_loop.max_vz_m_s``): a compensation that is
    clipped downstream is never delivered, and the inner loop keeps the rest of the jump."""

    def __init__(
        self,
        kp1: float = 1.0,
        kd1: float = 0.1,
        max_vz_m_s: float = 1.0,
        max_rate_m_s: float = 0.8,
    ) -> None:
        self.pd = PD(kp1, kd1, max_vz_m_s)
        self.comp = JumpCompensation(min(max_rate_m_s, self.pd.max_vz_m_s))
        self._last_t_s: float | None = None

    def reset(self) -> None:
        self.pd.reset()
        self.comp.reset()
        self._last_t_s = None

    def update(self, meas: AltitudeMeasurements, ref: Reference, detection: Detection) -> float:
        dt = 0.0 if self._last_t_s is None else meas.t_s - self._last_t_s
        self._last_t_s = meas.t_s
        c = self.comp.update(detection.delta_m, detection.fault, dt, ref.z_m - meas.y_v_m)
        limit = self.pd.max_vz_m_s
        return c + max(-limit - c, min(limit - c, self.pd.law(meas, ref)))


@CONTROLLERS.register("altimeter_pd")
class AltimeterPD:
    """The PD of eq. (5.22) on y_r instead of y_v [m/s] (ignores vision and the detector)."""

    def __init__(self, kp1: float = 1.0, kd1: float = 0.1, max_vz_m_s: float = 1.0) -> None:
        self.pd = PD(kp1, kd1, max_vz_m_s)

    def reset(self) -> None:
        self.pd.reset()

    def update(self, meas: AltitudeMeasurements, ref: Reference, detection: Detection) -> float:
        on_altimeter = dataclasses.replace(meas, y_v_m=meas.y_r_m, t_v_s=meas.t_r_s)
        return self.pd.update(on_altimeter, ref, detection)
