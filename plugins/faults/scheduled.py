"""The thesis's simulated altimeter faults (section 5.2.3): uniform random values in windows."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from plugins.base import AltimeterContext, ParamSpec
from plugins.faults import ALTIMETER_FAULTS

THESIS_WINDOWS_S = ((5.0, 6.0), (15.0, 17.0), (25.0, 28.0))


@ALTIMETER_FAULTS.register("scheduled")
class ScheduledFault:
    """delta ~ U[low_m, high_m] while start <= t < end for each window, 0 elsewhere [m].

    Thesis 5.2.3: "a uniform random generator with range [0.01, 0.2] added to the internal loop
    measurement at times 5-6 s, 15-17 s and 25-28 s". The Simulink Uniform Random Number block
    draws a new value every sample time (default 0.1 s) and holds it, so by default a new
    value is drawn every ``sample_period_s`` = 0.1 s counted from each window start: 10, 20
    and 30 draws. Each draw is a step of the reading, which the inner loop differentiates at
    100 Hz, so a shorter period means more and larger kicks of the vehicle (and a larger
    RMSE for every controller); a period as long as the window gives one constant bias per
    window. Values are drawn at ``reset`` and indexed by time, so they do not depend on how
    often ``delta`` is called.
    """

    parameters: ClassVar[dict[str, ParamSpec]] = {
        "low_m": ParamSpec(default=0.01, lower=-1.0, upper=1.0, unit="m"),
        "high_m": ParamSpec(default=0.2, lower=-1.0, upper=1.0, unit="m"),
        "sample_period_s": ParamSpec(default=0.1, lower=0.001, upper=10.0, unit="s"),
    }

    def __init__(
        self,
        windows_s: Sequence[Sequence[float]] = THESIS_WINDOWS_S,
        low_m: float = 0.01,
        high_m: float = 0.2,
        sample_period_s: float = 0.1,
    ) -> None:
        self.windows_s = tuple((float(a), float(b)) for a, b in windows_s)
        for start, end in self.windows_s:
            if not end > start:
                raise ValueError(f"fault window ({start}, {end}) must have end > start")
        if not high_m >= low_m:
            raise ValueError(f"high_m ({high_m}) must be >= low_m ({low_m})")
        if not sample_period_s > 0.0:
            raise ValueError(f"sample_period_s must be > 0, got {sample_period_s}")
        self.low_m, self.high_m = float(low_m), float(high_m)
        self.sample_period_s = float(sample_period_s)
        self._values: list[list[float]] = []

    def reset(self, rng: np.random.Generator) -> None:
        self._values = [
            rng.uniform(
                self.low_m, self.high_m, math.ceil((end - start) / self.sample_period_s - 1e-9)
            ).tolist()
            for start, end in self.windows_s
        ]

    def delta(self, ctx: AltimeterContext) -> float:
        if not self._values:
            raise RuntimeError("ScheduledFault.reset(rng) must be called before delta()")
        for (start, end), values in zip(self.windows_s, self._values, strict=True):
            if start <= ctx.t_s < end:
                k = int((ctx.t_s - start) / self.sample_period_s + 1e-9)
                return values[min(k, len(values) - 1)]
        return 0.0
