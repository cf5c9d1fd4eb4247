"""Laws of the table pass (thesis 6.3): the altimeter's range sensor jumps by the table height
when the surface below changes, and the inner loop obeys the jump.

- ``jump_comp``: the PD of eq. (5.22) on y_v plus :class:`JumpCompensation` of the estimated
  fault r1 = y_r - y_v (``detection.delta_m``) while the detector flags a fault (FTC 1 with
  k_a = 1, eq. 5.28, shaped by the inner loop's response instead of clipped, and started
  early from the vehicle's unexplained vertical speed).
- ``altimeter_pd``: the same PD on the autopilot's own altitude y_r (no vision): what the
  autopilot's altitude hold does, the uncorrected baseline that climbs by the table height.
"""

from __future__ import annotations

import dataclasses
import math

from plugins.base import AltitudeMeasurements, Detection, Reference
from plugins.controllers import CONTROLLERS
from plugins.controllers.inner_model import CommandHistory, InnerLoopModel
from plugins.controllers.pd import PD, check_gain

TICK_SMOOTHING = 0.2
"""Weight of the newest outer-tick spacing in its running mean (``JumpCompensation``)."""


class JumpCompensation:
    """Cancels what the inner loop does with a step of the altimeter bias r1 [m].

    The inner PI (eq. 5.23) sees a step of the bias as a one-sample spike of d/dt y_r, which
    the rotors cannot deliver (they saturate), and as the step ki2 * jump of its integral,
    which they do deliver: the vehicle moves by -jump through ki2 / (s^2 + kp2 s + ki2).
    Velocity c added to v_ref moves it by G = (kp2 s + ki2) / (s^2 + kp2 s + ki2) of the
    injected total int c, so the injected total that cancels the jump is the jump through
    the first-order lag 1 / (1 + tau s), tau = kp2 / ki2 (``inner_lag_s``): c starts at
    jump / tau and decays. The step is seen at the first altimeter sample after it
    (``t_r_s``); the lag is advanced from the step's estimated time (half a sample interval
    before that sample) at once, and the injected total follows the lagged goal at most
    ``max_rate_m_s``. The same at the table's near edge (r1 drops by the height) and its far
    edge (r1 comes back).

    The altimeter publishes every 0.2 s, the vehicle reacts within 0.05 s: the jump shows
    first in ``push_m_s``, the vertical speed the commands do not explain (the fault's push,
    s H delta). While the lag has settled (no jump still being acted on), a push of at least
    ``early_push_m_s`` starts a jump before the altimeter shows it: against the compensation
    in place it is the release of all of it (the surface dropped back); otherwise a new jump
    of at least what the push's growth shows (its slope / ki2; less when the rotors
    saturate), dated from the push's growth. The altimeter's sample then takes over; if it
    shows no jump within ``confirm_s``, or the push falls below ``early_push_m_s`` (a jump's
    push lasts about kp2 / ki2), the goal returns to r1's (a false start costs the injection
    of those ticks). ``min_jump_m``: the smallest jump started early.

    While the gate is off the goal is held and the baseline follows r1, except for a release:
    when r1 comes back towards its baseline (the surface below drops back, e.g. leaving the
    table, where r1 near 0 lets the gate fall mid-way) the goal keeps following r1 back
    towards zero."""

    def __init__(
        self,
        max_rate_m_s: float = 1.0,
        inner_lag_s: float = 1.0,
        push_accel_m_s2: float = 10.0,
        early_push_m_s: float = 0.0,
        min_jump_m: float = 0.1,
        confirm_s: float = 0.35,
    ) -> None:
        self.max_rate_m_s = check_gain("max_rate_m_s", max_rate_m_s, lower=1e-9)
        self.inner_lag_s = check_gain("inner_lag_s", inner_lag_s, lower=1e-3)
        self.push_accel_m_s2 = check_gain("push_accel_m_s2", push_accel_m_s2, lower=1e-3)
        self.early_push_m_s = check_gain("early_push_m_s", early_push_m_s)
        self.min_jump_m = check_gain("min_jump_m", min_jump_m)
        self.confirm_s = check_gain("confirm_s", confirm_s, lower=1e-3)
        self.max_age_s = 0.25
        self.reset()

    def reset(self) -> None:
        self.injected_m = 0.0
        self.rate_m_s = 0.0
        self.goal_m = 0.0  # r1's change since the baseline, held while the gate is off
        self.applied_m = 0.0  # the goal the lag follows: goal_m, or an early jump's
        self.shaped_m = 0.0
        self._baseline: float | None = None
        self._t_s: float | None = None
        self._t_r_s: float | None = None
        self._now_s = 0.0
        self._sample_interval_s = 0.0
        self._tick_s = 0.0  # the outer ticks' spacing, smoothed [s]
        self._push_m_s = 0.0
        self._early: tuple[float, float, float] | None = None  # (t_s, goal, expected goal)

    def _early_jump(
        self, goal: float, t_s: float, dt_s: float, push_m_s: float
    ) -> tuple[float, float]:
        """(goal, age [s]) after the early test on the fault's push ``push_m_s`` [m/s]."""
        slope = (push_m_s - self._push_m_s) / dt_s
        self._push_m_s = push_m_s
        if self._early is not None:
            t0, held, expected = self._early
            if (goal - held) * (expected - held) >= 0.5 * (expected - held) ** 2:
                self._early = None  # the altimeter shows the jump: r1's own goal from now on
                return goal, 0.0
            if t_s - t0 > self.confirm_s or abs(push_m_s) < self.early_push_m_s:
                self._early = None  # no jump came, or the push faded: back to r1's goal
                return goal, 0.0
            return expected, 0.0
        settled = abs(goal - self.shaped_m) < self.min_jump_m  # no jump seen or still acted on
        if self.early_push_m_s <= 0.0 or abs(push_m_s) < self.early_push_m_s or not settled:
            return goal, 0.0
        if abs(goal) >= self.min_jump_m and push_m_s * goal < 0.0:
            jump = -goal  # pushed back against the compensation: the surface dropped back
            age = abs(push_m_s) / (self.push_accel_m_s2 * abs(goal))
        elif slope * push_m_s > 0.0:
            # a new jump: at least what the push's growth shows (the rotors may saturate it)
            jump = math.copysign(abs(slope) / self.push_accel_m_s2, push_m_s)
            age = abs(push_m_s / slope)
            if abs(jump) < self.min_jump_m:
                return goal, 0.0
        else:
            return goal, 0.0
        self._early = (t_s, goal, goal + jump)
        # y_i shows the push about a tick late (its own sample age, the command's delay)
        return goal + jump, min(age + dt_s, self.max_age_s)

    def _goal(self, r1_m: float, gate: bool) -> float:
        """The injected total that would cancel r1's change since the baseline [m]."""
        assert self._baseline is not None
        target = r1_m - self._baseline
        if gate:
            return target
        if target * self.goal_m < 0.0:
            target = 0.0  # r1 went past its baseline: release all, inject nothing new
        if abs(target) < abs(self.goal_m):
            return target  # release
        self._baseline = r1_m - self.goal_m
        return self.goal_m

    def update(
        self,
        r1_m: float,
        gate: bool,
        t_s: float,
        t_r_s: float | None = None,
        push_m_s: float = 0.0,
        now_s: float | None = None,
    ) -> float:
        """Velocity to add [m/s] at outer tick ``t_s`` [s] (increasing: e.g. the frame's
        time; the spacing of the ticks is how long a command is expected to stay in force);
        ``t_r_s``: when the altimeter sample in r1 was taken [s] (None: at ``t_s``);
        ``push_m_s``: the vehicle's vertical speed the commands do not explain (model minus
        y_i) [m/s]; ``now_s``: when the command goes out [s] (None: ``t_s``). The injected
        total counts each command for the time it was in force (``now_s`` to the next
        ``now_s``): frames that arrive together replace a command before its tick is over."""
        t_r = t_s if t_r_s is None else t_r_s
        now = t_s if now_s is None else max(now_s, t_s)
        if self._baseline is None or self._t_s is None:
            self._baseline = r1_m - self.goal_m
            self._t_s, self._t_r_s, self._now_s = t_s, t_r, now
            return 0.0
        if t_s <= self._t_s:
            return self.rate_m_s  # the same tick again: the command in force goes on
        horizon = t_s - self._t_s
        elapsed = max(0.0, now - self._now_s)
        self._t_s, self._now_s = t_s, now
        self.injected_m += self.rate_m_s * elapsed  # what the command in force delivered
        lag = self.inner_lag_s
        keep = math.exp(-elapsed / lag)
        self.shaped_m = self.applied_m + (self.shaped_m - self.applied_m) * keep
        self.goal_m = self._goal(r1_m, gate)
        goal, early_age = self._early_jump(self.goal_m, now, horizon, push_m_s)
        new_sample = self._t_r_s is not None and t_r > self._t_r_s
        if new_sample:
            assert self._t_r_s is not None
            self._sample_interval_s = t_r - self._t_r_s
            self._t_r_s = t_r
        # the step in y_r happened about half a sample interval before the sample that shows it
        age = max(0.0, now - t_r + 0.5 * self._sample_interval_s) if new_sample else 0.0
        age = max(age, early_age)
        self.shaped_m += (goal - self.applied_m) * (1.0 - math.exp(-age / lag))
        self.applied_m = goal
        # aim at where the lag will be when this command ends, one (smoothed) tick from now:
        # the frame spacing jitters (0.06 / 0.07 s at 15 Hz on a 100 Hz clock), and closing
        # each tick's deficit over that tick's own spacing made the command saw-tooth
        a = TICK_SMOOTHING if self._tick_s > 0.0 else 1.0
        self._tick_s += a * (horizon - self._tick_s)
        tick = self._tick_s
        ahead = goal + (self.shaped_m - goal) * math.exp(-tick / lag)
        want = (ahead - self.injected_m) / tick
        self.rate_m_s = max(-self.max_rate_m_s, min(self.max_rate_m_s, want))
        return self.rate_m_s


@CONTROLLERS.register("jump_comp")
class JumpCompensatedPD:
    """v_ref = c + PD(y_v) (eq. 5.22) [m/s], with c the jump compensation: c first, at most
    ``max_rate_m_s``, then the PD within what is left of +-``max_vz_m_s``. The sum must stay
    within the vehicle's own velocity limit (``inner_loop.max_vz_m_s``): a compensation that is
    clipped downstream is never delivered, and the inner loop keeps the rest of the jump.

    The fault's push is the model of the fault-free inner loop (kp2, ki2 at ``inner_period_s``,
    :class:`~plugins.controllers.inner_model.InnerLoopModel`) driven by the commands sent
    ``command_delay_s`` earlier, minus y_i. Stability: c is open-loop in the height (a
    function of r1 and of the push, which an exact model makes independent of v_ref), so the
    loop is the PD's (thesis Proposition 1); a model error feeds back only through an early
    start, which the altimeter confirms or takes back within ``confirm_s``."""

    def __init__(
        self,
        kp1: float = 1.0,
        kd1: float = 0.1,
        max_vz_m_s: float = 1.0,
        max_rate_m_s: float = 1.0,
        kp2: float = 10.0,
        ki2: float = 10.0,
        inner_period_s: float = 0.01,
        command_delay_s: float = 0.0,
        early_push_m_s: float = 0.06,
    ) -> None:
        self.pd = PD(kp1, kd1, max_vz_m_s)
        ki2 = check_gain("ki2", ki2, lower=1e-6)  # the jump acts through the integral
        self.model = InnerLoopModel(kp2, ki2, inner_period_s, command_delay_s)
        self.commands = CommandHistory(keep_s=command_delay_s + 1.0)
        self.comp = JumpCompensation(
            min(max_rate_m_s, self.pd.max_vz_m_s),
            inner_lag_s=self.model.kp2 / ki2,
            push_accel_m_s2=ki2,
            early_push_m_s=early_push_m_s,
        )
        self._started = False
        self.push_m_s = 0.0

    def reset(self) -> None:
        self.pd.reset()
        self.comp.reset()
        self.commands.clear()
        self._started = False
        self.push_m_s = 0.0

    def update(self, meas: AltitudeMeasurements, ref: Reference, detection: Detection) -> float:
        if not self._started:
            self.model.reset(meas.y_i_m_s, meas.t_s)
            self._started = True
        self.push_m_s = self.model.advance(self.commands, meas.t_s) - meas.y_i_m_s
        tick = meas.t_s if meas.t_v_s is None else meas.t_v_s  # the frame's: increasing
        c = self.comp.update(
            detection.delta_m, detection.fault, tick, meas.t_r_s, self.push_m_s, meas.t_s
        )
        limit = self.pd.max_vz_m_s
        w = c + max(-limit - c, min(limit - c, self.pd.law(meas, ref)))
        self.commands.append(meas.t_s, w)
        return w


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
