"""Vision altitude y_v for the lock-step runner: true altitude + noise, at a rate, with a delay."""

from __future__ import annotations

from collections import deque

import numpy as np


class VisionAltitude:
    """Samples the true altitude (first at t = 0, then every ``period_s``, or every
    ``period_s`` + U(-jitter_s, jitter_s) when ``jitter_s`` > 0: a variable frame rate) with
    white noise of std ``noise_m``; a sample taken at t becomes available at t + ``delay_s``.

    ``observe(t, z)`` is called at every inner-loop step; ``latest(t)`` gives the newest
    available (t_sample, y_v), or None before the first one arrives. Noise and jitter draw
    from ``rng`` (no draws for the zero ones).
    """

    def __init__(
        self,
        period_s: float,
        delay_s: float,
        noise_m: float,
        rng: np.random.Generator,
        jitter_s: float = 0.0,
    ) -> None:
        if not (period_s > 0.0 and delay_s >= 0.0 and noise_m >= 0.0):
            raise ValueError("need period_s > 0, delay_s >= 0, noise_m >= 0")
        if not 0.0 <= jitter_s < period_s:
            raise ValueError(f"need 0 <= jitter_s < period_s, got {jitter_s} and {period_s}")
        self.period_s, self.delay_s, self.noise_m = period_s, delay_s, noise_m
        self.jitter_s = jitter_s
        self._rng = rng
        self._next_s = 0.0
        self._pending: deque[tuple[float, float]] = deque()
        self._latest: tuple[float, float] | None = None

    def observe(self, t_s: float, z_m: float) -> None:
        if t_s >= self._next_s - 1e-9:
            noise = float(self._rng.normal(0.0, self.noise_m)) if self.noise_m > 0.0 else 0.0
            self._pending.append((t_s, z_m + noise))
            jitter = self.jitter_s * float(self._rng.uniform(-1.0, 1.0)) if self.jitter_s else 0.0
            self._next_s += self.period_s + jitter

    def latest(self, t_s: float) -> tuple[float, float] | None:
        while self._pending and self._pending[0][0] + self.delay_s <= t_s + 1e-9:
            self._latest = self._pending.popleft()
        return self._latest
