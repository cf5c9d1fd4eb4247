"""The autopilot's altimeter (barometer + downward range fusion) with an additive fault model.

API used by both vehicles (reduced z-axis and 6-DOF)::

    alt = Altimeter(settings.altimeter, fault, rotor_radius_m, rng)
    y_r = alt.sample(t_s, altitude_m, surface_m, vz_m_s, thrust_over_weight)  # every inner step
    alt.published        # (t_s, y_r) of the latest reading shared with the outside, or None
    alt.truth.arrays()   # {"t_s", "delta_m", "published"}: the true fault of every sample
"""

from __future__ import annotations

from array import array

import numpy as np

from core.vehicle_settings import AltimeterSettings
from plugins.base import AltimeterContext, AltimeterFault

MAX_TRUTH_SAMPLES = 400_000
"""Samples of truth kept (> 1 h at the 100 Hz inner rate, ~7 MB); older ones are dropped."""


class AltimeterTruth:
    """Ground truth for detection scoring: time, true fault delta [m], published flag per sample.

    Compact typed arrays, bounded: beyond ``max_samples`` the oldest quarter is dropped, so a
    long-running SITL keeps the latest hour instead of growing without bound. The columns
    behave as sequences (``len``, ``[-1]``); :meth:`arrays` copies them out.
    """

    def __init__(self, max_samples: int = MAX_TRUTH_SAMPLES) -> None:
        if max_samples < 4:
            raise ValueError(f"max_samples must be >= 4, got {max_samples}")
        self.max_samples = max_samples
        self.t_s = array("d")
        self.delta_m = array("d")
        self.published = array("b")
        self.discarded = 0

    def append(self, t_s: float, delta_m: float, published: bool) -> None:
        if len(self.t_s) >= self.max_samples:
            n = self.max_samples // 4
            for column in (self.t_s, self.delta_m, self.published):
                del column[:n]
            self.discarded += n
        self.t_s.append(t_s)
        self.delta_m.append(delta_m)
        self.published.append(published)

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "t_s": np.array(self.t_s, dtype=np.float64),
            "delta_m": np.array(self.delta_m, dtype=np.float64),
            "published": np.array(self.published, dtype=bool),
        }


class Altimeter:
    """y_r = altitude + delta + noise (thesis eq. 5.17), sampled at the caller's (inner) rate.

    ``altitude`` is the true height above the floor, which the fused altimeter should report;
    every deviation (GE pressure and turbulence, a range jump over a table) is the fault
    plugin's delta, so delta is also the detection ground truth. Noise is white Gaussian with
    std ``settings.noise_m``. A reading is published every ``settings.period_s`` (first at the
    first sample). ``rng`` seeds the fault (its own child stream) and the noise.
    """

    def __init__(
        self,
        settings: AltimeterSettings,
        fault: AltimeterFault,
        rotor_radius_m: float,
        rng: np.random.Generator,
    ) -> None:
        self.period_s = settings.period_s
        self.noise_m = settings.noise_m
        self.rotor_radius_m = rotor_radius_m
        self.fault = fault
        fault_rng, self._noise_rng = rng.spawn(2)
        fault.reset(fault_rng)
        self.truth = AltimeterTruth()
        self.published: tuple[float, float] | None = None
        self._next_publish_s: float | None = None

    def sample(
        self,
        t_s: float,
        altitude_m: float,
        surface_m: float = 0.0,
        vz_m_s: float = 0.0,
        thrust_over_weight: float = 1.0,
    ) -> float:
        """The reading y_r [m] at ``t_s``; records the true delta and maybe publishes.
        ``thrust_over_weight``: the rotors' thrust over the weight (the GE faults' rotor wash)."""
        ctx = AltimeterContext(
            t_s=t_s,
            altitude_m=altitude_m,
            height_m=altitude_m - surface_m,
            surface_m=surface_m,
            vz_m_s=vz_m_s,
            rotor_radius_m=self.rotor_radius_m,
            thrust_over_weight=thrust_over_weight,
        )
        delta = float(self.fault.delta(ctx))
        noise = float(self._noise_rng.normal(0.0, self.noise_m)) if self.noise_m > 0.0 else 0.0
        y_r = altitude_m + delta + noise
        if self._next_publish_s is None:
            self._next_publish_s = t_s
        publish = t_s >= self._next_publish_s - 1e-9
        if publish:
            self.published = (t_s, y_r)
            self._next_publish_s += self.period_s
        self.truth.append(t_s, delta, publish)
        return y_r
