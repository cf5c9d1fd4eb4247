"""Measurement latency: a stream's samples become visible delay_s after they were taken."""

from __future__ import annotations

from collections import deque
from typing import Any, ClassVar

from plugins.base import ParamSpec, RotorGeometry, resolve_params
from plugins.effects import EFFECTS


@EFFECTS.register("latency")
class Latency:
    """Delay line: step(t, x) returns the newest sample taken at or before t - delay_s.

    Works with any sample spacing (variable dt) and any value type (float, array, record).
    Before the first sample is old enough it returns the oldest sample (a held start value).
    Stateful: reset() then step(t_s, value) with non-decreasing t_s.
    """

    family: ClassVar[str] = "latency"
    parameters: ClassVar[dict[str, ParamSpec]] = {
        "delay_s": ParamSpec(default=0.05, lower=0.0, upper=2.0, unit="s"),
    }

    def __init__(self, geometry: RotorGeometry, **params: float) -> None:
        self.delay_s = resolve_params("latency", self.parameters, params)["delay_s"]
        self._buf: deque[tuple[float, Any]] = deque()

    def reset(self) -> None:
        """Drop every buffered sample."""
        self._buf.clear()

    def step(self, t_s: float, value: Any) -> Any:
        """Record ``value`` taken at ``t_s`` [s]; return what is visible at ``t_s``."""
        if self._buf and t_s < self._buf[-1][0]:
            raise ValueError(f"latency: time went backwards ({t_s} < {self._buf[-1][0]})")
        self._buf.append((t_s, value))
        visible_t = t_s - self.delay_s
        while len(self._buf) > 1 and self._buf[1][0] <= visible_t:
            self._buf.popleft()
        return self._buf[0][1]
