"""A firmware flight faster than real time: the same ``gcs fly --firmware F`` flight at speed 1
and at speed X, repeated, with the wall time, the physics' real-time factor and the results.

Each flight is ``gcs fly --firmware F --controller C --seed N --speed S --json ...`` inside a
loopback-only network namespace (this script re-executes itself under ``unshare -n``): PX4 is
lock-stepped to the physics, which paces simulation time at S x real time; ArduCopter gets
``--speedup S`` and the physics answers its frames. ``--firmware-param`` adds firmware
parameters to every flight (e.g. ``SIM_RATE_HZ=400`` for ArduCopter: fewer, longer physics
frames). Printed per flight: speed, wall seconds, the physics' real-time factor, RMSE,
precision, recall, landed; then per speed the mean and the spread (max - min) of the RMSE, and
whether every flight at speed X lies within the speed-1 range widened by its spread.

Needs the firmware (``GEBRIDGE_PX4`` / ``GEBRIDGE_ARDUCOPTER``); without it the script says so
and exits 0 without flying.

Usage: python benchmarks/bench_firmware_speed.py --firmware px4 --speeds 1,3 --repeats 2
       [--seed 1] [--controller pd] [--firmware-param NAME=VALUE] [--json speed.json]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ENV = {"px4": "GEBRIDGE_PX4", "arducopter": "GEBRIDGE_ARDUCOPTER"}
ENV_INSIDE = "GEBRIDGE_NETNS"
GCS_MAIN = "from lab.cli import app; app(prog_name='gcs')"
STOP_LINE = re.compile(r"stopped at .* ([0-9]+) frames/s \(([0-9.]+)x real time\)")


def fly(args: argparse.Namespace, speed: float, n: int) -> dict[str, Any]:
    out = (args.out / f"{args.firmware}-x{speed:g}-{n}").resolve()
    out.mkdir(parents=True, exist_ok=True)
    run_json = out / "fly.json"
    cmd = [sys.executable, "-c", GCS_MAIN, "fly", "--firmware", args.firmware,
           "--controller", args.controller, "--seed", str(args.seed), "--speed", f"{speed:g}",
           "--rerun", "off", "--json", str(run_json)]  # fmt: skip
    for p in args.firmware_param:
        cmd += ["--firmware-param", p]
    t0 = time.monotonic()
    with (out / "gcs.log").open("wb") as log:
        done = subprocess.run(cmd, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, timeout=900)
    wall = time.monotonic() - t0
    runs = json.loads(run_json.read_text()).get("runs", [{}]) if run_json.is_file() else [{}]
    r = dict(runs[0])
    tlog = (r.get("files") or {}).get("tlog")
    physics_log = (ROOT / tlog).parent / "physics-firmware.log" if tlog else None
    text = physics_log.read_text(errors="replace") if physics_log and physics_log.is_file() else ""
    m = STOP_LINE.search(text)
    return {
        "speed": speed, "repeat": n, "wall_s": round(wall, 1), "rc": done.returncode,
        "realtime_factor": float(m.group(2)) if m else None, "rmse": r.get("rmse"),
        "precision": r.get("precision"), "recall": r.get("recall"),
        "landed": bool(r.get("landed")), "error": r.get("error"),
    }  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--firmware", choices=sorted(ENV), required=True)
    ap.add_argument("--speeds", default="1,3")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--controller", default="pd")
    ap.add_argument("--firmware-param", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--out", type=Path, default=Path("runs/bench_firmware_speed"))
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    if not os.environ.get(ENV[args.firmware]):
        print(f"bench_firmware_speed: skipped: set {ENV[args.firmware]} to a built binary")
        return 0
    if os.environ.get(ENV_INSIDE) != "1":
        script = 'ip link set lo up && exec "$@"'
        env = {**os.environ, ENV_INSIDE: "1"}
        os.execvpe("unshare", ["unshare", "-n", "bash", "-c", script, "bash", sys.executable,
                               *sys.argv], env)  # fmt: skip
    speeds = [float(s) for s in args.speeds.split(",")]
    rows = []
    for n in range(args.repeats):
        for speed in speeds:
            row = fly(args, speed, n)
            rows.append(row)
            print(json.dumps(row), flush=True)
    print(
        f"\n{'speed':>5s} {'wall s':>7s} {'x rt':>6s} {'RMSE [m]':>9s} {'P':>5s} {'R':>5s} landed"
    )
    for r in rows:
        rt = "-" if r["realtime_factor"] is None else f"{r['realtime_factor']:.2f}"
        rmse = "-" if r["rmse"] is None else f"{r['rmse']:.4f}"
        p = "-" if r["precision"] is None else f"{r['precision']:.2f}"
        rc = "-" if r["recall"] is None else f"{r['recall']:.2f}"
        print(
            f"{r['speed']:5g} {r['wall_s']:7.1f} {rt:>6s} {rmse:>9s} {p:>5s} {rc:>5s} {r['landed']}"
        )
    base = [r["rmse"] for r in rows if r["speed"] == speeds[0] and r["rmse"] is not None]
    lo, hi = (min(base), max(base)) if base else (np.nan, np.nan)
    spread = hi - lo
    for speed in speeds:
        vals = [r["rmse"] for r in rows if r["speed"] == speed and r["rmse"] is not None]
        inside = all(lo - spread - 1e-9 <= v <= hi + spread + 1e-9 for v in vals) if vals else False
        print(
            f"speed {speed:g}: RMSE mean {np.mean(vals) if vals else np.nan:.4f}, spread "
            f"{(max(vals) - min(vals)) if vals else np.nan:.4f} over {len(vals)}; within the "
            f"speed-{speeds[0]:g} range +- its spread ({lo:.4f}..{hi:.4f} +- {spread:.4f}): "
            f"{inside}"
        )
    if args.json:
        args.json.write_text(json.dumps({"rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
