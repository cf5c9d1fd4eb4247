"""gap-bench cases from ArduPilot SITL's OWN multicopter physics (``arducopter --model quad``,
libraries/SITL/SIM_Multicopter.cpp, SIM_Frame.cpp, SIM_Motor.cpp, SIM_Battery.cpp), flown by
the real ArduCopter firmware under a scripted MAVLink mission
(:mod:`lab.diagnose.generators.ardupilot_session`), read back from the firmware's own
DataFlash logs with :func:`simgap.logs.load_log` (which picks the columns: CTUN.ThO,
XKF1 height, SIM2 truth).

Withheld effects, through ArduPilot's own sim parameters: drag (SIM_Frame ``refSpd``: the
speed reached at ``refAngle`` tilt sets the body drag area, lower = more drag), motor lag
(SIM_Motor ``slew_max``: the motor command's slew-rate limit), battery sag (SIM_Frame
``battCapacityAh``: the capacity SIM_Battery discharges, SIM_Frame.cpp ``battery->setup``;
the ``SIM_BATT_CAP_AH`` parameter is only given a default there and read nowhere else, so
setting it changes nothing; the firmware's voltage compensation off, ``MOT_BAT_VOLT_MAX``
0), a GE-induced altimeter bias and stochastic GE-induced altimeter episodes
(``SIM_BARO_GLITCH`` set by the script from the true height: ArduPilot's SITL has no ground
effect, on thrust or barometer; SIM_Frame.cpp / SIM_Multicopter.cpp have no height-dependent
term and SITL.cpp no such parameter). Ground-effect thrust is therefore not a case here (the
project's physics behind the JSON bridge has it). Needs GEBRIDGE_ARDUCOPTER (the binary) and
``unshare``.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from lab.diagnose.generators.cases import GeneratorCase, split_plans
from lab.diagnose.pseudo_real import fit_command_delay_s
from simgap.logs import FlightLog, load_log
from simgap.stochastic import FAMILY as STOCHASTIC_FAMILY
from simgap.vehicle import VehicleDescription

MASS_KG = 3.0
DIAGONAL_M = 0.35
DISC_AREA_M2 = 0.385
"""SIM_Frame.h default_model: 3 kg, 0.35 m diagonal, 0.385 m^2 total disc area."""
ROTOR_RADIUS_M = math.sqrt(DISC_AREA_M2 / 4.0 / math.pi)
HOLD_S = 6.0
SPEEDUP = 8
"""Firmware time per wall time at most (a busy machine gives less; the mission keeps
firmware time)."""
KINDS: tuple[str, ...] = (
    "none",
    "drag",
    "actuator_lag",
    "thrust_scale_drift",
    "altimeter_ground_effect",
    STOCHASTIC_FAMILY,
    "double:drag+thrust_scale_drift",
    "double:altimeter_ground_effect+actuator_lag",
)
SLEW_MAX_PER_S = (0.55, 0.85)
BATTERY_AH = (4.0, 6.0)
"""Ranges of the withheld motor slew limit [1/s] and battery capacity [Ah]. 29.3 A at hover
(SIM_Frame.h): a session of four flights draws ~1.4 Ah, i.e. 8-12 minutes of hover per pack,
a common size for a 3 kg quad; the resting voltage then falls ~4-6 % over the session
(SIM_Battery.cpp's state-of-charge table) and the thrust with its square. At 1.5-3 /s no
candidate closed any of the lag cases' test gap; at 0.42 /s the vehicle did not land (no
disarm within 240 s)."""
BASELINE_FRAME: dict[str, float] = {"mdrag_coef": 0.0}
"""SIM_Frame overrides of every case: ArduPilot's rotor momentum drag off (SIM_Motor.cpp
applies it on the z axis too, "a 'hack' to compensate for incorrect modelling of the variation
of thrust with inflow velocity": with the default 0.2 every clean flight holds a vertical
drag of ~0.25 m/s^2 per m/s that the diagnoser's nominal model lacks and rightly finds), as
rotorpy's aerodynamics are off outside its drag cases. The drag cases add the body drag
(``refSpd``)."""


@dataclass(frozen=True)
class Withheld:
    """SIM_Frame model overrides, firmware parameters, and the script's barometer glitch."""

    frame: dict[str, float] = field(default_factory=dict)
    params: dict[str, float] = field(default_factory=dict)
    baro: dict[str, Any] | None = None


@lru_cache(maxsize=1)
def nominal_vehicle() -> VehicleDescription:
    """What the diagnoser is told: the airframe of SIM_Frame's default quad (rotor radius
    from its disc area, arm half the diagonal) and the command timing identified once on a
    clean firmware flight (as gap-bench does for the project's simulator)."""
    base = VehicleDescription.of(
        mass_kg=MASS_KG,
        rotor_radius_m=ROTOR_RADIUS_M,
        arm_length_m=DIAGONAL_M / 2.0,
        n_rotors=4,
        gravity_m_s2=9.80665,
    )
    clean = GeneratorCase("ardupilot-sitl", -1, "none", (), Withheld(), 12345)
    heights = [k * ROTOR_RADIUS_M for k in (12.0, 6.0, 9.0, 4.0)]
    bins = run_session(clean, [heights], Path(tempfile.mkdtemp(prefix="gapbench-ap-calib-")))
    return replace(base, command_delay_s=fit_command_delay_s(load_log(bins[0]), base))


def _withheld_for(kind: str, rng: np.random.Generator) -> tuple[Withheld, tuple[str, ...]]:
    frame: dict[str, float] = {}
    params: dict[str, float] = {}
    baro: dict[str, Any] | None = None
    names = kind.removeprefix("double:").split("+") if kind != "none" else []
    for name in names:
        if name == "drag":
            frame["refSpd"] = float(rng.uniform(2.5, 4.0))
        elif name == "actuator_lag":
            frame["slew_max"] = float(rng.uniform(*SLEW_MAX_PER_S))
        elif name == "thrust_scale_drift":
            frame["battCapacityAh"] = float(rng.uniform(*BATTERY_AH))
            params["MOT_BAT_VOLT_MAX"] = 0.0
        elif name == "altimeter_ground_effect":
            amp = float(rng.uniform(0.1, 0.3) * rng.choice((-1.0, 1.0)))
            baro = {
                "mode": "ge_bias",
                "amplitude_m": amp,
                "decay_z_over_r": float(rng.uniform(1.0, 2.0)),
            }
        elif name == STOCHASTIC_FAMILY:
            baro = {"mode": "episodes", "rate_hz": float(rng.uniform(1.0, 2.0)),
                    "magnitude_m": float(rng.uniform(0.2, 0.4))}  # fmt: skip
        else:
            raise ValueError(
                f"unknown ArduPilot SITL case kind {kind!r}; choose from {', '.join(KINDS)}"
            )
    return Withheld(frame, params, baro), tuple(names)


def cases(n: int, seed: int = 0, kinds: Sequence[str] = KINDS) -> list[GeneratorCase]:
    """``n`` cases cycling through ``kinds``, parameters from ``seed``."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        kind = kinds[i % len(kinds)]
        withheld, truth = _withheld_for(kind, rng)
        out.append(
            GeneratorCase("ardupilot-sitl", i, kind, truth, withheld, int(rng.integers(2**31)))
        )
    return out


def firmware_path() -> Path:
    fw = os.environ.get("GEBRIDGE_ARDUCOPTER")
    if not fw or not Path(fw).is_file():
        raise ValueError("GEBRIDGE_ARDUCOPTER must name a built arducopter SITL binary")
    return Path(fw)


def default_params(firmware: Path) -> list[Path]:
    """ArduPilot's own SITL copter defaults (Tools/autotest/default_params/copter.parm of the
    firmware's source tree, as sim_vehicle.py loads them), when the binary sits in its tree."""
    for parent in firmware.parents:
        p = parent / "Tools" / "autotest" / "default_params" / "copter.parm"
        if p.is_file():
            return [p]
    return []


def run_session(
    case: GeneratorCase,
    flights: Sequence[Sequence[float]],
    workdir: Path,
    defaults: Sequence[Path] | None = None,
    json_config: Path | None = None,
    speedup: int = SPEEDUP,
) -> list[Path]:
    """Fly the flights in one firmware session inside a loopback-only namespace; the .bin
    of each flight, in order. ``json_config``: on the project's physics with that config
    (``defaults`` then the project's parameter file) instead of ArduPilot's own."""
    firmware = firmware_path()
    w: Withheld = case.withheld
    spec = {
        "firmware": str(firmware),
        "defaults": [str(p) for p in (default_params(firmware) if defaults is None else defaults)],
        "json_config": str(json_config) if json_config else None,
        "workdir": str(workdir),
        "frame": w.frame if json_config else {**BASELINE_FRAME, **w.frame},
        "params": {"SIM_BARO_RND": 0.0, "SIM_WIND_SPD": 0.0, **w.params},
        "flights": [list(h) for h in flights],
        "hold_s": HOLD_S,
        "speedup": speedup,
        "seed": case.seed,
        "baro": w.baro,
        "rotor_radius_m": ROTOR_RADIUS_M,
    }
    workdir.mkdir(parents=True, exist_ok=True)
    spec_path = workdir / "spec.json"
    spec_path.write_text(json.dumps(spec), encoding="utf-8")
    script = 'ip link set lo up && exec "$@"'
    done = subprocess.run(
        ["unshare", "-n", "bash", "-c", script, "bash", sys.executable, "-m",
         "lab.diagnose.generators.ardupilot_session", str(spec_path)],
        capture_output=True, text=True, timeout=1800, cwd=Path(__file__).resolve().parents[3],
    )  # fmt: skip
    lines = done.stdout.strip().splitlines()
    if not lines:
        raise RuntimeError(f"ArduPilot session printed nothing: {done.stderr[-2000:]}")
    result = json.loads(lines[-1])
    if "error" in result:
        raise RuntimeError(f"ArduPilot session failed: {result['error']} (see {workdir})")
    return [Path(p) for p in result["logs"]]


def fly_case(
    case: GeneratorCase, out_dir: Path | None = None
) -> tuple[list[FlightLog], list[FlightLog]]:
    """Train (2) and test (2) flights of a case at disjoint heights, from the .bin files."""
    train, test = split_plans(ROTOR_RADIUS_M, rest_height_m=0.0, hold_s=HOLD_S)
    flights = [h for h, _, _ in (*train, *test)]
    root = out_dir or Path(tempfile.mkdtemp(prefix="gapbench-ardupilot-"))
    bins = run_session(case, flights, root / f"case{case.index}")
    logs = [load_log(p) for p in bins]
    names = ["train0", "train1", "test0", "test1"]
    logs = [replace(g, name=f"ardupilot{case.index}-{n}") for g, n in zip(logs, names, strict=True)]
    return logs[:2], logs[2:]
