"""Real ArduCopter firmware on the PROJECT's physics (``sitl --ardupilot-json``) with ground-
effect thrust that the diagnoser is not told of, diagnosed from the firmware's own .bin logs.

``python -m lab.diagnose.generators.ardupilot_json_ge OUT_DIR [GE_MODEL]`` (needs
GEBRIDGE_ARDUCOPTER): four flights at gap-bench's train / test heights (Bebop-sized,
r = 0.0762 m), the physics with GE model GE_MODEL (default ``thesis``) and no altimeter
fault; then ``gcs diagnose --train <2 .bin> --test <2 .bin>`` with a nominal vehicle without
GE. Prints the verdict, its band and which columns and truth were used.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from lab.diagnose.generators.ardupilot_sitl_cases import Withheld, run_session
from lab.diagnose.generators.cases import GeneratorCase, split_plans
from simgap.logs import load_log
from simgap.pipeline import diagnose, to_json
from simgap.vehicle import VehicleDescription

ROOT = Path(__file__).resolve().parents[3]
PARAMS = ROOT / "sitl" / "data" / "arducopter-bebop.parm"
BEBOP = VehicleDescription.of(mass_kg=0.5, rotor_radius_m=0.0762, arm_length_m=0.12, n_rotors=4)
"""The nominal vehicle of the diagnosis: the embedded config's airframe, no GE."""
REST_HEIGHT_M = 0.05


def main(argv: list[str]) -> int:
    out = Path(argv[0])
    ge = argv[1] if len(argv) > 1 else "thesis"
    out.mkdir(parents=True, exist_ok=True)
    config = out / "physics.yaml"
    config.write_text(
        f"ground_effect: {{name: {ge}, params: {{}}}}\n"
        "altimeter: {fault: {name: none, params: {}}}\n",
        encoding="utf-8",
    )
    train, test = split_plans(BEBOP.airframe.rotor_radius_m, REST_HEIGHT_M, hold_s=6.0)
    case = GeneratorCase("ardupilot-json", 0, "ground_effect_thrust", ("ground_effect_thrust",),
                         Withheld(), seed=1)  # fmt: skip
    bins = run_session(
        case, [h for h, _, _ in (*train, *test)], out / "session",
        defaults=[PARAMS], json_config=config, speedup=1,
    )  # fmt: skip
    logs = [load_log(p) for p in bins]
    report = diagnose(logs[:2], logs[2:], BEBOP, seed=1)
    data = to_json(report)
    (out / "diagnosis.json").write_text(json.dumps(data, indent=2), encoding="utf-8")
    v = data["verdict"]
    print(f"logs: {', '.join(map(str, bins))}")
    for name, chosen in data["columns_from"].items():
        print(f"{name}: truth {chosen.get('truth')}; thrust_cmd {chosen.get('thrust_cmd')}")
    band = data["where"]["z_over_R_band"]
    print(f"withheld: ground_effect {ge}; verdict: {v['family']} ({v['effect']}) {v['status']}, "
          f"closure {100 * v['closure_test']:.0f} %, band z/R {band}")  # fmt: skip
    for r in data["ranking"][:5]:
        print(f"  {r['family']:26s} {r['effect']:24s} weight {r['weight']:.3f} "
              f"closure {100 * r['closure_test']:.0f} %")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
