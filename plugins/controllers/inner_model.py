"""``inner_model``: cancel what the autopilot's inner loop will do with the faulty altitude.

Beyond the thesis (5.2.2). The inner PI of eq. (5.23) tracks v_ref with d/dt y_r = vz +
d/dt delta, so with the inner closed loop G(s) = (kp2 s + ki2) / (s^2 + kp2 s + ki2) the
vehicle's vertical speed is vz = G (v_ref - s delta): a fault moves the vehicle by -G delta.
The GCS knows every v_ref it sent and kp2, ki2, so it runs G on its own commands (the
fault-free inner loop, ``InnerLoopModel``) and reads the fault's effect off the inertial
vertical speed: d_v = v_model - y_i = d/dt (G delta), D = integral d_v = G delta, known one
outer step after the vehicle moved (the altimeter's 0.2 s samples would show delta itself
only up to 0.2 s later). D is pulled towards the detector's estimate (``detection.delta_m``,
the Kalman filter's) with time constant ``anchor_s`` so model errors do not drift. (Inverting
G to first order, D + d_v / 8.9 s^-1, was measured worse: it amplifies y_i noise.) The law
sends

    v_ref = c + PD(y_v^)   with   c = (D(t) - D(t - dt)) / dt,

so the injected displacement equals D (the inner loop carries it through the same G, which
cancels the fault's displacement G delta), and the PD (eq. 5.22 gains) acts on e_dot =
zdot_ref - y_i and on the vision height, optionally brought forward by its age with y_i
(``predict_vision``: y_v^ = y_v + y_i (t - t_v), the vision delay; off by default, it adds
y_i noise and gained nothing at 50-75 ms).

The command delay (link, a loaded autopilot) is part of the model: a bank of models, each
driven by the commands sent 0, 0.05, ... ``max_delay_s`` earlier, is scored on y_i while no
fault is flagged, and the best one is used (``DelayedModelBank``). Without it a delay of 0.3 s
turns the cancellation into positive feedback (twin: RMSE 0.12 vs PD 0.037). When even the best
model misses y_i by more than ``trust_rms_m_s`` RMS, nothing is injected (the law is the PD).

Smoothness (``smooth_s`` = tau > 0): c = (D - injected) / tau instead of / dt: each step
closes the deficit over tau rather than over one step, so the injected displacement follows D
through a first-order lag and the deficit is spread, not lost. D carries the inertial speed
y_i's noise straight into c (c ~ v_model - y_i each step); the lag low-passes it at
1 / (2 pi tau), at the cost of a cancellation error of about tau dD/dt while the fault changes
(the ground effect changes over seconds). tau = 0 is the original law.

On the SITL the lag alone bought little (issue 23): its flights' c carried the vehicle's real
1-4 Hz motion (the fault's turbulence tones, 0.2-2 Hz, and the altimeter noise the autopilot's
PI obeys, through G), not y_i noise (y_i - true vz: 5 mm/s RMS), so c kept reversing by a few
cm/s every step. ``smooth_band_m_s`` = b > 0 is a play (backlash) on c: c moves only as far as
it must to stay within +-b of the lagged c, so reversals smaller than 2 b are not sent while a
sustained change is followed with an offset of at most b; the deficit is carried as before
(what is not injected now stays in D - injected), so nothing of D is lost. The total
variation counts every reversal (an L1 measure), which the play removes and a low-pass only
shrinks.

Stability: with an exact model d_v does not depend on v_ref, so the observer adds no loop;
the loop is the PD on the (delay-compensated) height through G, stable for kp1 / (1 + kd1)
> 0 (thesis Proposition 1) as long as kp1 stays well below the inner loop's bandwidth (~9
rad/s here). Model error e_G feeds back through c with gain |e_G| < 1 at the gains used
(kp2, ki2 off by 50 % still converges in the twin). Saturation: c is clipped to
+-``max_comp_m_s`` first, the PD gets what is left of +-``max_vz_m_s``, and the model is
driven by the command actually sent, so a clipped command is not counted as delivered.
"""

from __future__ import annotations

import bisect
import math
from collections import deque

from plugins.base import AltitudeMeasurements, Detection, Reference
from plugins.controllers import CONTROLLERS
from plugins.controllers.pd import check_gain


class InnerLoopModel:
    """The fault-free inner loop: u = kp2 (w - v) + I, I' = ki2 (w - v), v' = u [m/s, m/s^2],
    stepped at ``period_s`` (as the autopilot's 100 Hz PI), its command w the one sent
    ``delay_s`` before each step (``CommandHistory``)."""

    def __init__(self, kp2: float, ki2: float, period_s: float, delay_s: float = 0.0) -> None:
        self.kp2 = check_gain("kp2", kp2, lower=1e-9)
        self.ki2 = check_gain("ki2", ki2)
        self.period_s = check_gain("inner_period_s", period_s, lower=1e-4)
        self.delay_s = check_gain("delay_s", delay_s)
        self.reset()

    def reset(self, v_m_s: float = 0.0, t_s: float = 0.0) -> None:
        self.v_m_s = v_m_s
        self.integral_m_s2 = 0.0
        self.t_s = t_s

    def advance(self, commands: CommandHistory, t_to_s: float) -> float:
        """Run the model up to ``t_to_s`` [s]; returns its speed [m/s]."""
        h = self.period_s
        while self.t_s + h <= t_to_s + 1e-9:
            err = commands.at(self.t_s - self.delay_s) - self.v_m_s
            self.integral_m_s2 += self.ki2 * err * h
            self.v_m_s += (self.kp2 * err + self.integral_m_s2) * h
            self.t_s += h
        return self.v_m_s


class CommandHistory:
    """Velocity commands [m/s] by the time they were sent [s]; ``at(t)`` is the one in force
    at t (0 before the first). Keeps ``keep_s`` of history."""

    def __init__(self, keep_s: float) -> None:
        self.keep_s = keep_s
        self._t: deque[float] = deque()
        self._w: deque[float] = deque()

    def clear(self) -> None:
        self._t.clear()
        self._w.clear()

    def append(self, t_s: float, w_m_s: float) -> None:
        self._t.append(t_s)
        self._w.append(w_m_s)
        while len(self._t) > 2 and self._t[1] < t_s - self.keep_s:
            self._t.popleft()
            self._w.popleft()

    def at(self, t_s: float) -> float:
        i = bisect.bisect_right(self._t, t_s + 1e-9) - 1
        return self._w[i] if i >= 0 else 0.0


class DelayedModelBank:
    """Inner-loop models for candidate command delays; the one whose speed has matched y_i
    best (squared error, exponential forgetting with ``memory_s``) is the vehicle's. It starts
    at the shortest delay and hands over only to a model whose error is below ``switch_ratio``
    of the current one's (in a steady hover all models agree and noise would pick any)."""

    def __init__(
        self,
        kp2: float,
        ki2: float,
        period_s: float,
        delays_s: tuple[float, ...],
        memory_s: float,
        switch_ratio: float = 0.7,
    ) -> None:
        self.models = [InnerLoopModel(kp2, ki2, period_s, d) for d in delays_s]
        self.memory_s = check_gain("memory_s", memory_s, lower=1e-3)
        self.switch_ratio = check_gain("switch_ratio", switch_ratio, lower=1e-3, upper=1.0)
        self.reset()

    def reset(self, v_m_s: float = 0.0, t_s: float = 0.0) -> None:
        for m in self.models:
            m.reset(v_m_s, t_s)
        self.errors = [0.0] * len(self.models)
        self.best = 0

    @property
    def delay_s(self) -> float:
        """The identified command delay [s]."""
        return self.models[self.best].delay_s

    @property
    def rms_error_m_s(self) -> float:
        """RMS mismatch of the chosen model against y_i [m/s]."""
        return math.sqrt(self.errors[self.best])

    def advance(
        self, commands: CommandHistory, t_s: float, y_i_m_s: float, dt_s: float, learn: bool
    ) -> float:
        """Advance every model to ``t_s``, score it on ``y_i_m_s`` when ``learn`` (no fault:
        a fault's own effect on y_i must not pass for a delay); the best one's speed."""
        keep = math.exp(-dt_s / self.memory_s) if learn else 1.0
        for k, m in enumerate(self.models):
            e = m.advance(commands, t_s) - y_i_m_s
            self.errors[k] = keep * self.errors[k] + (1.0 - keep) * e * e
        best = min(range(len(self.models)), key=self.errors.__getitem__)
        if self.errors[best] < self.switch_ratio * self.errors[self.best]:
            self.best = best
        return self.models[self.best].v_m_s


@CONTROLLERS.register("inner_model")
class InnerModelFTC:
    """v_ref = c + PD(y_v) [m/s] with the inner-loop fault cancellation c (see the module).

    Defaults: the Table 5.5 PD gains' defaults of eq. (5.22) (kp1 = 1, kd1 = 0.1; set them per
    scenario), the inner loop of config.yaml (kp2 = ki2 = 10 at 100 Hz), anchor 1 s.
    ``gated``: inject only while ``detection.fault`` (the estimate runs always); ``smooth_s``:
    the injection's lag [s] (0: all of the deficit at each step); ``smooth_band_m_s``: the
    play on c [m/s] (0: none).
    """

    def __init__(
        self,
        kp1: float = 1.0,
        kd1: float = 0.1,
        max_vz_m_s: float = 1.0,
        kp2: float = 10.0,
        ki2: float = 10.0,
        inner_period_s: float = 0.01,
        anchor_s: float = 1.0,
        max_comp_m_s: float = 0.8,
        predict_vision: bool = False,
        gated: bool = False,
        max_delay_s: float = 1.0,
        delay_step_s: float = 0.05,
        delay_memory_s: float = 5.0,
        trust_rms_m_s: float = 0.1,
        smooth_s: float = 0.0,
        smooth_band_m_s: float = 0.0,
    ) -> None:
        self.kp1 = check_gain("kp1", kp1)
        self.kd1 = check_gain("kd1", kd1)
        if not self.kp1 / (1.0 + self.kd1) > 0.0:
            raise ValueError("kp1 / (1 + kd1) must be > 0 (thesis Proposition 1)")
        self.max_vz_m_s = check_gain("max_vz_m_s", max_vz_m_s, lower=1e-9)
        max_delay_s = check_gain("max_delay_s", max_delay_s, upper=5.0)
        step = check_gain("delay_step_s", delay_step_s, lower=1e-3)
        delays = tuple(k * step for k in range(int(max_delay_s / step + 1e-9) + 1))
        self.bank = DelayedModelBank(kp2, ki2, inner_period_s, delays, delay_memory_s)
        self.commands = CommandHistory(keep_s=max_delay_s + 1.0)
        self.trust_rms_m_s = check_gain("trust_rms_m_s", trust_rms_m_s, lower=1e-6)
        self.anchor_s = check_gain("anchor_s", anchor_s, lower=1e-3)
        self.max_comp_m_s = min(check_gain("max_comp_m_s", max_comp_m_s), self.max_vz_m_s)
        self.predict_vision = bool(predict_vision)
        self.gated = bool(gated)
        self.smooth_s = check_gain("smooth_s", smooth_s, upper=10.0)
        self.smooth_band_m_s = check_gain("smooth_band_m_s", smooth_band_m_s, upper=1.0)
        self.reset()

    def reset(self) -> None:
        self._t_s: float | None = None
        self.commands.clear()
        self.effect_m = 0.0
        """D = G delta, the fault's displacement of the vehicle so far [m]."""
        self._injected_m = 0.0
        self._c_m_s = 0.0
        """The injection c last sent [m/s] (the play's position)."""

    def _estimate(self, meas: AltitudeMeasurements, detection: Detection, dt: float) -> float:
        """D [m] at ``meas.t_s``, ``dt`` [s] after the previous step."""
        v_model = self.bank.advance(
            self.commands, meas.t_s, meas.y_i_m_s, dt, learn=not detection.fault
        )
        self.effect_m += (v_model - meas.y_i_m_s) * dt
        self.effect_m += min(1.0, dt / self.anchor_s) * (detection.delta_m - self.effect_m)
        return self.effect_m

    def update(self, meas: AltitudeMeasurements, ref: Reference, detection: Detection) -> float:
        if self._t_s is None:
            self.bank.reset(meas.y_i_m_s, meas.t_s)
            dt = 0.0
        else:
            dt = max(0.0, meas.t_s - self._t_s)
        self._t_s = meas.t_s
        effect = self._estimate(meas, detection, dt)
        trusted = self.bank.rms_error_m_s <= self.trust_rms_m_s
        injecting = dt > 0.0 and trusted and (detection.fault or not self.gated)
        want = self._injection_rate(effect - self._injected_m, dt) if injecting else 0.0
        c, w = self._command(want, self._pd(meas, ref), injecting)
        if dt > 0.0:
            self._c_m_s = c
        self._injected_m += c * dt
        if not trusted or (self.gated and not detection.fault):
            self._injected_m = effect
        self.commands.append(meas.t_s, w)
        return w

    def _injection_rate(self, deficit_m: float, dt: float) -> float:
        """The injection [m/s] that closes ``deficit_m`` = D - injected over ``smooth_s``."""
        return deficit_m / max(dt, self.smooth_s)

    def _pd(self, meas: AltitudeMeasurements, ref: Reference) -> float:
        """The PD part of eq. (5.22) on the (optionally age-corrected) vision height [m/s]."""
        t_v = meas.t_s if meas.t_v_s is None else meas.t_v_s
        age = max(0.0, meas.t_s - t_v) if self.predict_vision else 0.0
        z_now = meas.y_v_m + meas.y_i_m_s * age
        return self.kp1 * (ref.z_m - z_now) + self.kd1 * (ref.vz_m_s - meas.y_i_m_s) + ref.vz_m_s

    def _command(self, want: float, pd: float, injecting: bool) -> tuple[float, float]:
        """(c, v_ref) [m/s] from the injection the deficit asks for and the PD part: c through
        the play and clipped to +-max_comp_m_s, the PD gets what is left of +-max_vz_m_s."""
        c = 0.0
        if injecting:
            band = self.smooth_band_m_s
            want = min(max(self._c_m_s, want - band), want + band)
            c = max(-self.max_comp_m_s, min(self.max_comp_m_s, want))
        limit = self.max_vz_m_s
        return c, c + max(-limit - c, min(limit - c, pd))
