"""Speed of the 6-DOF simulated vehicle against rotorpy's ``Multirotor.step``, same process.

Both hover at the same 1 ms physics step. rotorpy: its default Hummingbird airframe with
``cmd_motor_speeds`` at the hover speed (RK45 via scipy, aero on, as shipped). Ours:
``SimVehicle.step`` of the default configuration, i.e. RK4 rigid body, four lagged rotors,
per-rotor ground effect, IMU + altimeter + estimate and all inner loops at their rates; also
hovering half over a table (per-rotor height-map look-ups) and with drag and a ceiling.

    python benchmarks/bench_physics.py [--seconds 2.0] [--repeats 3]

Prints steps per second (best of ``repeats``), the real-time factor and the ratio to rotorpy.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from core.optional_extras import import_extra, main_needing_extras
from core.settings import load_settings
from sitl.vehicle import SimVehicle

DT_S = 0.001
HOVER_M = (0.0, 0.0, 1.0)


def rotorpy_hover() -> Callable[[int], None]:
    """n steps of rotorpy's Multirotor hovering (motor speeds at the hover value)."""
    purpose = "the rotorpy baseline of bench_physics.py"
    quad_params = import_extra("rotorpy.vehicles.hummingbird_params", purpose).quad_params
    Multirotor = import_extra("rotorpy.vehicles.multirotor", purpose).Multirotor

    vehicle = Multirotor(quad_params)
    hover_rad_s = np.sqrt(quad_params["mass"] * 9.81 / (4 * quad_params["k_eta"]))
    state = {
        "x": np.array(HOVER_M),
        "v": np.zeros(3),
        "q": np.array([0.0, 0.0, 0.0, 1.0]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(4, hover_rad_s),
    }
    control = {"cmd_motor_speeds": np.full(4, hover_rad_s)}

    def run(n: int) -> None:
        nonlocal state
        for _ in range(n):
            state = vehicle.step(state, control, DT_S)

    return run


def ours_hover(overrides: dict[str, object]) -> Callable[[int], None]:
    """n steps of SimVehicle hovering with the given settings overrides."""
    settings = load_settings(overrides={"clock.physics_dt_s": DT_S, **overrides})
    vehicle = SimVehicle.from_settings(settings, seed=0)
    vehicle.hover_at(HOVER_M)
    return vehicle.step


def steps_per_s(run: Callable[[int], None], seconds: float, repeats: int) -> float:
    """Best-of-``repeats`` steps per second, each timing about ``seconds`` long."""
    run(50)  # warm-up
    t0 = time.perf_counter()
    run(200)
    n = max(200, int(200 * seconds / max(time.perf_counter() - t0, 1e-9)))
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        run(n)
        best = max(best, n / (time.perf_counter() - t0))
    return best


@main_needing_extras
def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="length of one timing [s]")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    table = {"x_min_m": -1.0, "x_max_m": 0.0, "y_min_m": -1.0, "y_max_m": 1.0, "height_m": 0.5}
    cases: list[tuple[str, Callable[[int], None]]] = [
        ("rotorpy Multirotor.step (baseline)", rotorpy_hover()),
        ("SimVehicle.step, default config", ours_hover({})),
        ("SimVehicle.step, half over a table", ours_hover({"world.boxes": [table]})),
        (
            "SimVehicle.step, + drag + ceiling",
            ours_hover(
                {
                    "world.ceiling_m": 2.0,
                    "effects": [
                        {"name": "linear_drag", "params": {}},
                        {"name": "ceiling", "params": {}},
                    ],
                }
            ),
        ),
    ]
    baseline = None
    print(f"hover at {HOVER_M} m, physics step {DT_S * 1e3:g} ms, best of {args.repeats}")
    print(f"{'case':40s} {'steps/s':>10s} {'x real time':>12s} {'vs rotorpy':>11s}")
    for name, run in cases:
        rate = steps_per_s(run, args.seconds, args.repeats)
        baseline = baseline or rate
        print(f"{name:40s} {rate:10.0f} {rate * DT_S:12.1f} {rate / baseline:10.1f}x")


if __name__ == "__main__":
    main()
