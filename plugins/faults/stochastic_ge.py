"""Stochastic ground-effect altimeter faults: random episodes that grow near the ground."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from plugins.base import AltimeterContext, ParamSpec, resolve_params
from plugins.faults import ALTIMETER_FAULTS

N_TURBULENCE_TONES = 6
TURBULENCE_BAND_HZ = (0.2, 2.0)
MIN_RAMP_S = 0.2
RAMP_DOWN_S = (0.1, 0.5)


@dataclass(frozen=True, slots=True)
class FaultEpisode:
    """One fault episode: delta ramps from 0 to ``amplitude_m`` (signed) and back to 0."""

    start_s: float
    end_s: float
    ramp_up_s: float
    ramp_down_s: float
    amplitude_m: float

    def envelope(self, t_s: float) -> float:
        """0..1 shape at time ``t_s``: raised-cosine ramps at both ends, 1 in between."""
        rise = _smoothstep((t_s - self.start_s) / self.ramp_up_s)
        fall = _smoothstep((self.end_s - t_s) / self.ramp_down_s)
        return min(rise, fall)


def _smoothstep(x: float) -> float:
    """Raised cosine from 0 (x <= 0) to 1 (x >= 1), continuous first derivative."""
    x = min(max(x, 0.0), 1.0)
    return 0.5 - 0.5 * math.cos(math.pi * x)


@ALTIMETER_FAULTS.register("stochastic_ge")
class StochasticGroundEffectFault:
    """GE-induced altimeter fault delta(t) after thesis 5.2.3 (y_r = z + delta, eq. 5.17).

    Proximity p = clip((zone - z/R) / (zone - full), 0, 1), with z the height above the
    surface below and R = 4 r as in eq. (5.36) (R = 0.3048 m for the Bebop 2): p = 0 at and
    beyond z/R = ``zone_z_over_r`` (1.22 m), p = 1 at and below ``full_z_over_r`` (0.30 m).

    - Episodes start as a Poisson process of rate ``rate_hz`` * p, integrated over the real
      time between calls (cumulative hazard against an Exp(1) threshold, with the start
      time interpolated), so the episodes do not depend on the call rate at a constant
      height. At most one episode at a time; one starts at most once per call.
    - An episode lasts U(min_duration_s, max_duration_s), rises over U(0.2, max_ramp_up_s)
      (a gradual fault), falls over U(0.1, 0.5) s, and has a random sign (upward with
      probability ``p_upward``) and size U(0.2, 1) * ``magnitude_m``.
    - delta = amplitude * envelope(t) * p(z(t)) * w(t): it grows while the vehicle gets
      lower; w = ``ctx.rotor_wash`` (thrust / weight): the pressure fault needs the rotors'
      downwash, so a parked or disarmed vehicle has none and it fades in with the thrust.
    - A small turbulence term (six random tones in 0.2-2 Hz, standard deviation
      ``turbulence_m``, fixed at reset) scaled by p * w is always on near the ground.

    Defaults give 0.05-0.25 m at 0.3 m and 0.04-0.2 m at 0.48 m, about one episode every
    15-20 s when hovering at 0.3-0.5 m, nothing above 1.22 m.
    """

    parameters: ClassVar[dict[str, ParamSpec]] = {
        "magnitude_m": ParamSpec(default=0.25, lower=0.0, upper=1.0, unit="m"),
        "rate_hz": ParamSpec(default=0.08, lower=0.0, upper=2.0, unit="1/s"),
        "zone_z_over_r": ParamSpec(default=4.0, lower=1.0, upper=10.0, unit="-"),
        "full_z_over_r": ParamSpec(default=1.0, lower=0.0, upper=4.0, unit="-"),
        "min_duration_s": ParamSpec(default=2.0, lower=0.5, upper=10.0, unit="s"),
        "max_duration_s": ParamSpec(default=5.0, lower=0.5, upper=20.0, unit="s"),
        "max_ramp_up_s": ParamSpec(default=1.5, lower=MIN_RAMP_S, upper=5.0, unit="s"),
        "turbulence_m": ParamSpec(default=0.005, lower=0.0, upper=0.05, unit="m"),
        "p_upward": ParamSpec(default=0.5, lower=0.0, upper=1.0, unit="-"),
    }
    radius_scale: ClassVar[float] = 4.0

    def __init__(self, **params: float) -> None:
        values = resolve_params("stochastic_ge", self.parameters, params)
        if values["full_z_over_r"] >= values["zone_z_over_r"]:
            raise ValueError("stochastic_ge: full_z_over_r must be < zone_z_over_r")
        if values["min_duration_s"] > values["max_duration_s"]:
            raise ValueError("stochastic_ge: min_duration_s must be <= max_duration_s")
        self.magnitude_m = values["magnitude_m"]
        self.rate_hz = values["rate_hz"]
        self.zone_z_over_r = values["zone_z_over_r"]
        self.full_z_over_r = values["full_z_over_r"]
        self.min_duration_s = values["min_duration_s"]
        self.max_duration_s = values["max_duration_s"]
        self.max_ramp_up_s = values["max_ramp_up_s"]
        self.turbulence_m = values["turbulence_m"]
        self.p_upward = values["p_upward"]
        self._rng: np.random.Generator | None = None
        self.episode: FaultEpisode | None = None
        """The current (or last, until the next call after its end) episode, for logs."""

    def reset(self, rng: np.random.Generator) -> None:
        """Forget all state and draw the turbulence tones and the first hazard threshold."""
        self._rng = rng
        self._t_s: float | None = None
        self._hazard = 0.0
        self._threshold = float(rng.exponential())
        self.episode = None
        self._freq_hz = rng.uniform(*TURBULENCE_BAND_HZ, N_TURBULENCE_TONES)
        self._phase_rad = rng.uniform(0.0, 2.0 * math.pi, N_TURBULENCE_TONES)

    def proximity(self, height_m: float, rotor_radius_m: float) -> float:
        """0 (far) .. 1 (close) from the height above the surface below and r [m]."""
        s = height_m / (self.radius_scale * rotor_radius_m)
        p = (self.zone_z_over_r - s) / (self.zone_z_over_r - self.full_z_over_r)
        return min(max(p, 0.0), 1.0)

    def delta(self, ctx: AltimeterContext) -> float:
        """Fault [m] at ``ctx.t_s`` (non-decreasing between calls)."""
        if self._rng is None:
            raise RuntimeError("stochastic_ge: call reset(rng) before delta()")
        t = float(ctx.t_s)
        if self._t_s is None:
            self._t_s = t
        if t < self._t_s:
            raise ValueError(f"stochastic_ge: time went backwards ({t} < {self._t_s})")
        p = self.proximity(ctx.height_m, ctx.rotor_radius_m)
        self._advance(t, p)
        self._t_s = t
        value = self.episode.amplitude_m * self.episode.envelope(t) if self.episode else 0.0
        return p * ctx.rotor_wash * (value + self._turbulence(t))

    def _advance(self, t: float, p: float) -> None:
        """End the episode if due, else integrate the start hazard since the last free time."""
        assert self._t_s is not None and self._rng is not None  # set by update / reset
        free_since = self._t_s
        if self.episode is not None:
            if t < self.episode.end_s:
                return
            free_since = max(free_since, self.episode.end_s)
            self.episode = None
        rate = self.rate_hz * p
        self._hazard += rate * (t - free_since)
        if rate > 0.0 and self._hazard >= self._threshold:
            start = t - (self._hazard - self._threshold) / rate
            self.episode = self._draw_episode(start)
            self._hazard = 0.0
            self._threshold = float(self._rng.exponential())

    def _draw_episode(self, start_s: float) -> FaultEpisode:
        rng = self._rng
        assert rng is not None  # set by reset
        duration = rng.uniform(self.min_duration_s, self.max_duration_s)
        ramp_up = rng.uniform(MIN_RAMP_S, self.max_ramp_up_s)
        ramp_down = rng.uniform(*RAMP_DOWN_S)
        squeeze = min(1.0, duration / (ramp_up + ramp_down))
        sign = 1.0 if rng.random() < self.p_upward else -1.0
        size = rng.uniform(0.2, 1.0) * self.magnitude_m
        return FaultEpisode(
            start_s=start_s,
            end_s=start_s + duration,
            ramp_up_s=ramp_up * squeeze,
            ramp_down_s=ramp_down * squeeze,
            amplitude_m=sign * size,
        )

    def _turbulence(self, t_s: float) -> float:
        tones = np.cos(2.0 * math.pi * self._freq_hz * t_s + self._phase_rad)
        return self.turbulence_m * math.sqrt(2.0 / N_TURBULENCE_TONES) * float(tones.sum())
