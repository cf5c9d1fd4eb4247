"""Backward-difference rate of a signal that is held between samples (y_r every 0.2 s, vision)."""

from __future__ import annotations

import math


class SampledRate:
    """d/dt of a sampled signal over the real interval between its last two samples.

    ``update(t_sample_s, value)`` is called at every outer-loop step with the timestamp of the
    sample the caller holds; a timestamp that did not advance is the same sample, and the rate
    of the previous pair is held (a zero-order hold, so a value published every 0.2 s does not
    turn into a spike followed by zeros). The first sample has rate 0.
    """

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._t_s = -math.inf
        self._value = 0.0
        self.rate = 0.0

    def update(self, t_sample_s: float, value: float) -> float:
        """The rate [unit/s] after seeing ``value`` sampled at ``t_sample_s``."""
        if t_sample_s > self._t_s:
            if math.isfinite(self._t_s):
                self.rate = (value - self._value) / (t_sample_s - self._t_s)
            self._t_s = t_sample_s
            self._value = value
        return self.rate
