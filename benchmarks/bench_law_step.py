"""Cost of one outer-loop step of each bebop-hover row's law (issue 23: an optimising law must
stay well under 1 ms per step).

Feeds every row's law (``gcs.scenarios.make_controller``) the same ``--steps`` steps at 15 Hz:
a hover at the reference with a few mm of vision wobble, a few cm/s of y_i wobble and a
0.05 m fault flagged 40 % of the time, and prints the mean wall time of ``update`` [ms].

Usage: python benchmarks/bench_law_step.py [--steps 3000] [--rows pd,inner_model_smooth,...]
"""

from __future__ import annotations

import argparse
import time

from gcs.scenarios import bebop_hover, make_controller
from plugins.base import AltitudeMeasurements, Detection, Reference


def step_ms(row: str, steps: int) -> float:
    """Mean wall time of one ``update`` of ``row``'s law [ms]."""
    law, ref, dt = make_controller(bebop_hover(), row), Reference(0.48), 1.0 / 15.0
    t0 = time.perf_counter()
    for k in range(steps):
        meas = AltitudeMeasurements(
            t_s=k * dt, y_r_m=0.5, y_i_m_s=0.01 * (k % 7 - 3),
            y_v_m=0.48 + 0.002 * (k % 5 - 2), t_v_s=k * dt,
        )  # fmt: skip
        fault = k % 50 < 20
        law.update(meas, ref, Detection(fault, 0.5, (0.0, 0.0), 0.05 * fault, 0.0))
    return (time.perf_counter() - t0) / steps * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--rows", default="pd,ftc1,inner_model,inner_model_smooth,inner_model_l1")
    a = ap.parse_args()
    for row in (r.strip() for r in a.rows.split(",") if r.strip()):
        print(f"{row:22s} {step_ms(row, a.steps):.3f} ms per step")


if __name__ == "__main__":
    main()
