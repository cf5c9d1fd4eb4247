"""``gcs fly`` bebop-hover on real ArduCopter SITL firmware with the project's physics, and the
same mission on the built-in SITL, in one run (issue 13).

Each firmware flight, inside a loopback-only network namespace (``unshare -n``; this script
re-executes itself there), in its own scratch folder:

1. ``arducopter --model JSON:127.0.0.1 --defaults sitl/data/arducopter-bebop.parm[,extra]
   -I0 -w --home LAT,LON,ALT,0`` (MAVLink on tcp:5760, waits for the GCS there),
2. ``sitl --ardupilot-json --seed N --camera-url udpout://127.0.0.1:14561`` (the physics:
   6-DOF body, per-rotor ground effect, stochastic GE faults on the rangefinder rng_1),
3. ``gcs fly --arm --url tcp:127.0.0.1:5760 --camera-url udpin://0.0.0.0:14561
   --config sitl/data/arducopter-bebop.gcs.yaml --controller C --seed N --json ...`` (the GCS:
   streams, GUIDED velocity setpoints, SLAM on the camera link; y_i from the SLAM altitude's
   rate and J_th 0.1, see that file),
4. afterwards MOT_THST_HOVER (learned in flight) is read over the firmware's SERIAL1
   (tcp:5762) and compared with the physics' hover thrust fraction (0.40).

PX4 flights (``--vehicles px4``, needs ``GEBRIDGE_PX4``) are the one command
``gcs fly --firmware px4 --controller C --seed N --speed X --json ...`` (physics
``sitl --px4-sim`` + PX4 with sitl/data/px4-bebop.params, the GE fault on the barometer, gcs
settings sitl/data/px4-bebop.gcs.yaml); with ``--failure-study`` PD also flies with PX4's
baro ground-effect dead-zone off (EKF2_GND_EFF_DZ 0; the GEC column: 1 = PX4's default 4 m);
``--failure-controllers pd,inner_model`` names which controllers fly that row (default pd).

The built-in flights are ``gcs fly --controller C --seed N`` with the built-in SITL
(``--builtin-personality``, default ardupilot).

Printed: the table (vehicle, controller, seed, RMSE, precision, recall, latency, landed), the
firmware's learned hover throttle, the physics' lock-step rate against real time, and with
``--failure-study`` the thesis's failure on the firmware: the slope of the true height error
(truth_z - z_ref) on the true fault delta over the hold (-1: the vehicle follows the fault
completely, 0: not at all), for PD with GND_EFFECT_COMP 1 and 0 and for FTC 1.

Written: ``--json FILE`` = {"runs": [{"vehicle": "arducopter" | "builtin", "controller",
"seed", "rmse", "precision", "recall", "latency_ms", "landed", "files": {"tlog", "csv"}, ...}]}.

Needs the firmware: ``GEBRIDGE_ARDUCOPTER=/path/to/arducopter`` (docs/arducopter-firmware.md);
without it the script says so and exits 0 without flying.

Usage: python benchmarks/bench_firmware.py --seeds 5 --controllers pd,ftc1 --json fw.json
       [--vehicles arducopter,px4,builtin] [--failure-study [--failure-controllers pd,ftc1]]
       [--px4-speed 3]
       [--out runs/bench_firmware] [--timeout 240]
       python benchmarks/bench_firmware.py --from-json a.json b.json   (the runs of both, one table)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parents[1]
PARAMS = ROOT / "sitl" / "data" / "arducopter-bebop.parm"
GCS_CONFIG = ROOT / "sitl" / "data" / "arducopter-bebop.gcs.yaml"  # gcs fly on the firmware
ENV_FIRMWARE = "GEBRIDGE_ARDUCOPTER"
ENV_PX4 = "GEBRIDGE_PX4"
PX4_DZ_OFF = "EKF2_GND_EFF_DZ=0"
ENV_INSIDE = "GEBRIDGE_NETNS"
FIRMWARE_URL = "tcp:127.0.0.1:5760"
PARAM_URL = "tcp:127.0.0.1:5762"
CAMERA_SEND = "udpout://127.0.0.1:14561"
CAMERA_LISTEN = "udpin://0.0.0.0:14561"
GCS_MAIN = "from lab.cli import app; app(prog_name='gcs')"
FIRMWARE_READY = "Waiting for connection"  # AP_HAL_SITL UARTDriver, SERIAL0 on tcp:5760
HOVER_FRACTION = 0.40  # physics: weight / (4 T_max) = 1 / thrust_to_weight
HOVER_LINE = re.compile(r"hover thrust: command ([0-9.na]+) of max, x GE ([0-9.na]+)")
STOP_LINE = re.compile(r"stopped at .* ([0-9]+) frames/s \(([0-9.]+)x real time\)")


def reexec_in_namespace() -> None:
    """Run this script again inside a new loopback-only network namespace (never returns)."""
    cmd = [sys.executable, *sys.argv]
    script = 'ip link set lo up && exec "$@"'
    env = {**os.environ, ENV_INSIDE: "1"}
    os.execvpe("unshare", ["unshare", "-n", "bash", "-c", script, "bash", *cmd], env)


def stop(proc: subprocess.Popen[bytes], timeout_s: float = 5.0) -> int | None:
    """Terminate (then kill) a child this script started."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


def wait_for_text(path: Path, text: str, timeout_s: float) -> bool:
    """True once ``text`` appears in the log file at ``path`` (polled), False after timeout."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.is_file() and text in path.read_text(errors="replace"):
            return True
        time.sleep(0.2)
    return False


def read_param(name: str, timeout_s: float = 10.0) -> float | None:
    """One parameter of the firmware, read over its SERIAL1 link (None if it does not answer)."""
    from pymavlink import mavutil

    try:
        conn = mavutil.mavlink_connection(PARAM_URL, source_system=250, autoreconnect=False)
    except OSError:
        return None
    try:
        deadline = time.monotonic() + timeout_s
        next_ask = 0.0
        while time.monotonic() < deadline:
            if time.monotonic() >= next_ask:
                conn.mav.param_request_read_send(1, 1, name.encode(), -1)
                next_ask = time.monotonic() + 1.0
            msg = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
            if msg is not None and msg.param_id == name:
                return float(msg.param_value)
        return None
    finally:
        conn.close()


def physics_config(out: Path, seed: int) -> Path:
    """The physics' settings file: the embedded config (bebop-hover flies it unchanged)."""
    from core.settings import load_settings

    settings = load_settings(overrides={"seed": seed})
    path = out / "physics-config.yaml"
    path.write_text(yaml.safe_dump(settings.model_dump(mode="json"), sort_keys=False))
    return path


def home_arg() -> str:
    from core.settings import load_settings

    ap = load_settings().autopilot
    return f"{ap.home_lat_deg},{ap.home_lon_deg},{ap.home_alt_amsl_m},0"


def fly_json(run_json: Path) -> dict[str, Any]:
    if not run_json.is_file():
        return {"error": "gcs fly wrote no JSON"}
    runs = json.loads(run_json.read_text()).get("runs") or [{}]
    return dict(runs[0])


def fault_following(csv_path: str | None, after_step_s: float = 3.0) -> dict[str, float]:
    """Slope and correlation of the true height error (truth_z - z_ref) on the true fault
    delta over the hold (from ``after_step_s`` after the reference step)."""
    nan = {"slope": math.nan, "corr": math.nan, "err_rmse": math.nan}
    if not csv_path or not Path(csv_path).is_file():
        return nan
    df = pd.read_csv(csv_path)
    if not {"t", "z_ref", "truth_z", "delta_true"} <= set(df) or df.empty:
        return nan
    low = df["z_ref"] < df["z_ref"].iloc[0] - 1e-6
    step_t = float(df["t"][low].iloc[0]) if low.any() else float(df["t"].iloc[0])
    w = df[df["t"] >= step_t + after_step_s][["z_ref", "truth_z", "delta_true"]].dropna()
    if len(w) < 20 or float(w["delta_true"].std()) < 1e-6:
        return nan
    err = (w["truth_z"] - w["z_ref"]).to_numpy()
    delta = w["delta_true"].to_numpy()
    slope = float(np.polyfit(delta, err, 1)[0])
    return {
        "slope": slope,
        "corr": float(np.corrcoef(delta, err)[0, 1]),
        "err_rmse": float(np.sqrt(np.mean(err**2))),
    }


def record(vehicle: str, controller: str, seed: int, fly: dict[str, Any], **extra: Any) -> dict:
    files = fly.get("files") or {}
    rec = {
        "vehicle": vehicle,
        "controller": controller,
        "seed": seed,
        "rmse": fly.get("rmse"),
        "precision": fly.get("precision"),
        "recall": fly.get("recall"),
        "latency_ms": fly.get("median_latency_ms"),
        "slam_z_rmse": fly.get("slam_z_rmse"),
        "slam_scale": fly.get("slam_scale"),
        "landed": bool(fly.get("landed")),
        "files": {k: str(ROOT / files[k]) if files.get(k) else None for k in ("tlog", "csv")},
        "error": fly.get("error"),
        "fault_following": fault_following(str(ROOT / files["csv"]) if files.get("csv") else None),
    }
    rec.update(extra)
    return rec


def gcs_command(controller: str, seed: int, run_json: Path, *extra: str) -> list[str]:
    return [
        sys.executable, "-c", GCS_MAIN, "fly", "--controller", controller, "--seed", str(seed),
        "--rerun", "off", "--json", str(run_json), *extra,
    ]  # fmt: skip


def fly_firmware(
    firmware: Path,
    controller: str,
    seed: int,
    out: Path,
    timeout_s: float,
    gnd_effect_comp: int,
    gcs_config: Path = GCS_CONFIG,
) -> dict[str, Any]:
    """One flight on the firmware; the record includes the learned hover throttle and the
    physics' lock-step rate."""
    out.mkdir(parents=True, exist_ok=True)
    scratch = out / "firmware"
    shutil.rmtree(scratch, ignore_errors=True)
    scratch.mkdir()
    extra = scratch / "variant.parm"
    extra.write_text(f"GND_EFFECT_COMP {gnd_effect_comp}\n")
    logs = {name: (out / f"{name}.log").open("wb") for name in ("firmware", "physics", "gcs")}
    procs: list[subprocess.Popen[bytes]] = []
    try:
        physics = subprocess.Popen(
            [sys.executable, "-m", "sitl", "--ardupilot-json", "--config",
             str(physics_config(out, seed)), "--seed", str(seed), "--camera-url", CAMERA_SEND,
             "--home", home_arg()],
            cwd=ROOT, stdout=logs["physics"], stderr=subprocess.STDOUT,
        )  # fmt: skip
        procs.append(physics)
        fw = subprocess.Popen(
            [str(firmware), "--model", "JSON:127.0.0.1", "--defaults", f"{PARAMS},{extra}",
             "-I0", "-w", "--home", home_arg()],
            cwd=scratch, stdout=logs["firmware"], stderr=subprocess.STDOUT,
        )  # fmt: skip
        procs.append(fw)
        logs["firmware"].flush()
        if not wait_for_text(out / "firmware.log", FIRMWARE_READY, 60.0):
            return record("arducopter", controller, seed, {"error": "firmware did not start"})
        run_json = out / "fly.json"
        gcs = subprocess.Popen(
            gcs_command(controller, seed, run_json, "--arm", "--url", FIRMWARE_URL, "--camera-url",
                        CAMERA_LISTEN, "--config", str(gcs_config)),
            cwd=ROOT, stdout=logs["gcs"], stderr=subprocess.STDOUT,
        )  # fmt: skip
        procs.append(gcs)
        try:
            gcs.wait(timeout_s)
        except subprocess.TimeoutExpired:
            stop(gcs)
        hover = read_param("MOT_THST_HOVER") if fw.poll() is None else None
        fly = fly_json(run_json)
    finally:
        for p in reversed(procs):
            stop(p)
        for f in logs.values():
            f.close()
    text = (out / "physics.log").read_text(errors="replace")
    m = STOP_LINE.search(text)
    h = HOVER_LINE.search(text)
    return record(
        "arducopter", controller, seed, fly,
        gnd_effect_comp=gnd_effect_comp,
        mot_thst_hover=hover,
        hover_command=float(h.group(1)) if h else None,
        hover_command_x_ge=float(h.group(2)) if h else None,
        lockstep_frames_per_s=float(m.group(1)) if m else None,
        lockstep_realtime_factor=float(m.group(2)) if m else None,
    )  # fmt: skip


def fly_px4(
    controller: str, seed: int, out: Path, timeout_s: float, dz_on: int, speed: float
) -> dict[str, Any]:
    """One flight on PX4 through ``gcs fly --firmware px4``; the record includes the hover
    thrust PX4 commanded and the physics' lock-step rate (from the physics log of the run)."""
    out.mkdir(parents=True, exist_ok=True)
    run_json = out / "fly.json"
    extra = ["--firmware", "px4", "--speed", f"{speed:g}"]
    if not dz_on:
        extra += ["--firmware-param", PX4_DZ_OFF]
    with (out / "gcs.log").open("wb") as log:
        gcs = subprocess.Popen(
            gcs_command(controller, seed, run_json, *extra),
            cwd=ROOT, stdout=log, stderr=subprocess.STDOUT,
        )  # fmt: skip
        try:
            gcs.wait(timeout_s)
        except subprocess.TimeoutExpired:
            pass
        finally:
            stop(gcs, 15.0)
    fly = fly_json(run_json)
    tlog = (fly.get("files") or {}).get("tlog")
    physics_log = (ROOT / tlog).parent / "physics-firmware.log" if tlog else None
    text = physics_log.read_text(errors="replace") if physics_log and physics_log.is_file() else ""
    m = STOP_LINE.search(text)
    h = HOVER_LINE.search(text)
    return record(
        "px4", controller, seed, fly,
        gnd_effect_comp=dz_on,
        hover_command=float(h.group(1)) if h else None,
        hover_command_x_ge=float(h.group(2)) if h else None,
        lockstep_frames_per_s=float(m.group(1)) if m else None,
        lockstep_realtime_factor=float(m.group(2)) if m else None,
        speed=speed,
    )  # fmt: skip


def fly_builtin(
    controller: str, seed: int, out: Path, timeout_s: float, personality: str
) -> dict[str, Any]:
    out.mkdir(parents=True, exist_ok=True)
    config = out / "builtin-config.yaml"
    from core.settings import load_settings

    settings = load_settings(overrides={"autopilot.personality": personality})
    config.write_text(yaml.safe_dump(settings.model_dump(mode="json"), sort_keys=False))
    run_json = out / "fly.json"
    with (out / "gcs.log").open("wb") as log:
        gcs = subprocess.Popen(
            gcs_command(controller, seed, run_json, "--config", str(config)),
            cwd=ROOT, stdout=log, stderr=subprocess.STDOUT,
        )  # fmt: skip
        try:
            gcs.wait(timeout_s)
        except subprocess.TimeoutExpired:
            pass
        finally:
            stop(gcs)
    return record("builtin", controller, seed, fly_json(run_json), personality=personality)


def jsonable(x: Any) -> Any:
    """NaN/inf -> None, recursively (strict JSON)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, list):
        return [jsonable(v) for v in x]
    return x


def _f(x: Any, spec: str) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def render(runs: list[dict[str, Any]]) -> str:
    head = (
        f"{'vehicle':10s} {'ctrl':11s} {'GEC':>3s} {'seed':>4s} {'RMSE [m]':>8s} {'P':>5s} "
        f"{'R':>5s} {'SLAM z':>6s} {'lat ms':>6s} {'landed':>6s} {'slope':>6s} {'hover':>6s} "
        f"{'thr':>6s} {'x rt':>5s}"
    )
    lines = [head, "-" * len(head)]
    for r in runs:
        lines.append(
            f"{r['vehicle']:10s} {r['controller']:11s} {_f(r.get('gnd_effect_comp'), 'd'):>3s} "
            f"{r['seed']:4d} {_f(r['rmse'], '.4f'):>8s} {_f(r['precision'], '.2f'):>5s} "
            f"{_f(r['recall'], '.2f'):>5s} {_f(r.get('slam_z_rmse'), '.4f'):>6s} "
            f"{_f(r['latency_ms'], '.1f'):>6s} "
            f"{r['landed']!s:>6s} {_f(r['fault_following']['slope'], '+.2f'):>6s} "
            f"{_f(r.get('mot_thst_hover'), '.3f'):>6s} {_f(r.get('hover_command'), '.3f'):>6s} "
            f"{_f(r.get('lockstep_realtime_factor'), '.2f'):>5s}"
        )
    lines.append(
        "SLAM z: RMSE of the SLAM altitude against the truth [m] (in RMSE for every law alike); "
        "slope: d(truth_z - z_ref)/d(delta_true) over the hold (-1 = follows the fault); hover: "
        f"MOT_THST_HOVER after the flight (physics {HOVER_FRACTION:.2f}); thr: mean thrust the "
        "firmware commanded in hover (airborne, |vz| < 0.1 m/s), fraction of max; x rt: physics "
        "frames per wall second / frame rate"
    )
    groups: dict[tuple[str, str, Any], list[dict[str, Any]]] = {}
    for r in runs:
        groups.setdefault((r["vehicle"], r["controller"], r.get("gnd_effect_comp")), []).append(r)
    for (vehicle, controller, gec), rs in groups.items():
        rmse = [r["rmse"] for r in rs if r["rmse"] is not None]
        slopes = [r["fault_following"]["slope"] for r in rs]
        slopes = [s for s in slopes if s is not None and math.isfinite(s)]
        lines.append(
            f"mean {vehicle} {controller} GEC={_f(gec, 'd')}: RMSE "
            f"{_f(float(np.mean(rmse)) if rmse else math.nan, '.4f')} over {len(rmse)}, slope "
            f"{_f(float(np.mean(slopes)) if slopes else math.nan, '+.2f')}, landed "
            f"{sum(r['landed'] for r in rs)}/{len(rs)}, failed {sum(bool(r['error']) for r in rs)}"
        )
    lines += seed_wins(runs)
    return "\n".join(lines)


def seed_wins(
    runs: list[dict[str, Any]], law: str = "inner_model", against: tuple[str, ...] = ("pd", "ftc1")
) -> list[str]:
    """Per vehicle and GEC: on how many seeds ``law``'s RMSE is below each of ``against``'s
    (seeds where both flew and scored)."""
    rmse = {
        (r["vehicle"], r.get("gnd_effect_comp"), r["controller"], r["seed"]): r["rmse"]
        for r in runs
        if r["rmse"] is not None
    }
    out = []
    for vehicle, gec in sorted({(v, g) for v, g, c, _ in rmse if c == law}, key=str):
        for other in against:
            seeds = [
                s for v, g, c, s in rmse
                if (v, g, c) == (vehicle, gec, law) and (vehicle, gec, other, s) in rmse
            ]  # fmt: skip
            if seeds:
                wins = sum(rmse[vehicle, gec, law, s] < rmse[vehicle, gec, other, s] for s in seeds)
                tag = f"{vehicle} GEC={_f(gec, 'd')}"
                out.append(f"{tag}: {law} below {other} on {wins}/{len(seeds)} seeds")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--controllers", default="pd,ftc1")
    ap.add_argument(
        "--failure-study", action="store_true",
        help="also fly with the firmware's GE compensation off (ArduCopter GND_EFFECT_COMP 0, "
        "PX4 EKF2_GND_EFF_DZ 0)",
    )  # fmt: skip
    ap.add_argument(
        "--failure-controllers", default="pd", help="the controllers --failure-study flies"
    )
    ap.add_argument(
        "--vehicles", default="arducopter,builtin", help="which to fly: arducopter,px4,builtin"
    )
    ap.add_argument("--px4-speed", type=float, default=1.0, help="PX4 flights' speed factor")
    ap.add_argument("--builtin-personality", choices=["px4", "ardupilot"], default="ardupilot")
    ap.add_argument("--timeout", type=float, default=240.0, help="per flight [s]")
    ap.add_argument("--out", type=Path, default=Path("runs/bench_firmware"))
    ap.add_argument("--json", type=Path, default=Path("bench_firmware.json"))
    ap.add_argument(
        "--gcs-config", type=Path, default=GCS_CONFIG, help="gcs fly settings on the firmware"
    )
    ap.add_argument(
        "--from-json", type=Path, nargs="+", metavar="FILE",
        help="fly nothing: print the table of the runs in these --json files together",
    )  # fmt: skip
    args = ap.parse_args()
    if args.from_json:
        print(render([r for f in args.from_json for r in json.loads(f.read_text())["runs"]]))
        return 0
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # children stopped in finally
    vehicles = args.vehicles.split(",")
    firmware = os.environ.get(ENV_FIRMWARE, "")
    for name, env in (("arducopter", ENV_FIRMWARE), ("px4", ENV_PX4)):
        if name not in vehicles:
            continue
        path = os.environ.get(env)
        if not path:
            print(f"bench_firmware: skipped: set {env} to a built {name} SITL binary")
            return 0
        if not Path(path).is_file() or not os.access(path, os.X_OK):
            print(f"bench_firmware: {env}={path} is not an executable file")
            return 2
    if os.environ.get(ENV_INSIDE) != "1":
        reexec_in_namespace()
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    failure_controllers = [c.strip() for c in args.failure_controllers.split(",") if c.strip()]
    out = args.out.resolve()
    runs: list[dict[str, Any]] = []
    t0 = time.monotonic()
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        jobs: list[tuple[str, str, int]] = []
        for fw in ("arducopter", "px4"):
            if fw in vehicles:
                jobs += [(fw, c, 1) for c in controllers]
                if args.failure_study:
                    jobs += [(fw, c, 0) for c in failure_controllers]
        if "builtin" in vehicles:
            jobs += [("builtin", c, -1) for c in controllers]
        for vehicle, c, gec in jobs:
            tag = f"{vehicle}-{c}-gec{gec}" if gec >= 0 else f"{vehicle}-{c}"
            where = out / f"{tag}-s{seed}"
            if vehicle == "arducopter":
                rec = fly_firmware(
                    Path(firmware), c, seed, where, args.timeout, gec, args.gcs_config
                )
            elif vehicle == "px4":
                rec = fly_px4(c, seed, where, args.timeout, gec, args.px4_speed)
            else:
                rec = fly_builtin(c, seed, where, args.timeout, args.builtin_personality)
            runs.append(rec)
            print(
                f"[{time.monotonic() - t0:6.0f} s] {vehicle:10s} {c:11s} seed {seed}: rmse "
                f"{_f(rec['rmse'], '.4f')} landed {rec['landed']} {rec.get('error') or ''}",
                flush=True,
            )
            args.json.write_text(json.dumps(jsonable({"runs": runs}), indent=2) + "\n")
    print(render(runs))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
