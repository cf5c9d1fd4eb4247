"""The thesis's own sim-to-real gap as SITL logs (docs/diagnose-example.md).

Table 5.4 (simulation: PD best-to-worst 0.0214 / FTC 1 0.0172 / FTC 2 0.0155) and Table 5.5
(Bebop 2: 0.0514 / 0.0277 / 0.0474) disagree; the thesis blames slower, variable vision
(~15 Hz instead of the 20 Hz outer loop), latency, and altimeter faults that grow near the
ground (5.2.3). These logs are the project's simulator with exactly those differences added
to the thesis simulation: vision at 15 Hz with 50-90 ms delay, 80 ms altimeter latency, the
stochastic GE altimeter faults; the nominal simulator (``vehicle_for_example``) has the
thesis's eq. (5.36) ground effect, so GE thrust is no part of the gap.

    python -m lab.diagnose.thesis_example OUT_DIR   # writes flight0..5.csv and vehicle.yaml
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import yaml

from lab.diagnose.pseudo_real import BEBOP, Hidden, fly, holds_plan, nominal_vehicle
from simgap.logs import FlightLog, write_log
from simgap.vehicle import VehicleDescription

REAL = Hidden(
    ground_effect=("thesis", {}),
    fault=("stochastic_ge", {"rate_hz": 0.15}),
    effects=(("latency", {"delay_s": 0.08}),),
)
HEIGHTS_M = ((1.0, 0.48, 0.3, 0.48), (1.0, 0.48, 0.25, 0.6), (1.0, 0.4, 0.48, 0.3))
HOLD_S = 12.0


def vehicle_for_example() -> VehicleDescription:
    """The nominal simulator of the thesis: Bebop 2 with eq. (5.36) ground effect."""
    return nominal_vehicle(BEBOP, "thesis")


def thesis_logs(seed: int = 0) -> list[FlightLog]:
    """Six 48 s flights holding around the thesis's 0.48 m reference."""
    rng = np.random.default_rng(seed)
    logs = []
    for i in range(6):
        noise = {
            "altimeter_m": 0.002,
            "vision_m": 0.003,
            "vision_period_s": 1.0 / 15.0,
            "vision_delay_s": float(rng.uniform(0.05, 0.09)),
        }
        plan = holds_plan(HEIGHTS_M[i % len(HEIGHTS_M)], HOLD_S, 1.0)
        logs.append(fly(plan, BEBOP, REAL, rng, noise, name=f"flight{i}"))
    return logs


def main(out_dir: str) -> None:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for log in thesis_logs():
        write_log(log, out / f"{log.name}.csv")
    v = vehicle_for_example()
    a = v.airframe
    data = {
        "mass_kg": a.mass_kg,
        "rotor_radius_m": a.rotor_radius_m,
        "arm_length_m": a.arm_length_m,
        "ground_effect": v.ground_effect,
        "motor_time_constant_s": a.motor_time_constant_s,
        "command_delay_s": round(v.command_delay_s, 5),
    }
    (out / "vehicle.yaml").write_text(yaml.safe_dump(data), encoding="utf-8")
    print(f"wrote 6 flights and vehicle.yaml to {out}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "thesis-logs")
