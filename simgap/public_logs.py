"""Public real flight logs converted to the flight-log contract (docs/diagnose-real-logs.md).

Formats (the files stay outside the repository: their licences do not allow redistribution):

- ``neural-fly``: the Neural-Fly data set (O'Connell et al., Science Robotics 2022,
  github.com/aerorobotics/neural-fly, ``data/*/*.csv``): 50 Hz, motion-capture position ``p`` and
  velocity ``v`` [m, m/s, z up], desired position ``p_d``, body-to-world rotation ``R``,
  normalised thrust setpoint ``T_sp`` (0-1) -> truth_z, truth_vz, z_ref, x, y, roll, pitch,
  thrust_cmd.
- ``mocap-pose``: ``t,x,y,z,qx,qy,qz,qw`` motion-capture pose logs (e.g. the Crazyflie logs of
  github.com/XinLong-Li/air_garage_cflib, ``examples/mocap/mocap_data``) -> truth_z, x, y,
  roll, pitch (no thrust command: only the channels that need none can be built).

    python -m simgap.public_logs neural-fly IN.csv OUT.csv
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from simgap.logs import FlightLog, LogFormatError, write_log


def _vectors(series: pd.Series) -> np.ndarray:
    """A column of JSON lists ("[a, b, c]") as a 2-D array."""
    return np.array([json.loads(s) for s in series], dtype=np.float64)


def neural_fly(path: str | Path) -> FlightLog:
    """One Neural-Fly flight in the contract."""
    df = pd.read_csv(path)
    need = {"t", "p", "p_d", "v", "R", "T_sp"}
    if not need <= set(df.columns):
        raise LogFormatError(f"{path}: not a Neural-Fly log (needs columns {sorted(need)})")
    p, pd_, v = _vectors(df["p"]), _vectors(df["p_d"]), _vectors(df["v"])
    rot = _vectors(df["R"]).reshape(-1, 3, 3)
    cols = {
        "t": df["t"].to_numpy(np.float64),
        "truth_z": p[:, 2],
        "truth_vz": v[:, 2],
        "z_ref": pd_[:, 2],
        "x": p[:, 0],
        "y": p[:, 1],
        "roll": np.arctan2(rot[:, 2, 1], rot[:, 2, 2]),
        "pitch": -np.arcsin(np.clip(rot[:, 2, 0], -1.0, 1.0)),
        "thrust_cmd": _vectors(df["T_sp"])[:, 0],
    }
    return FlightLog(Path(path).stem, cols, source=f"neural-fly:{path}")


def mocap_pose(path: str | Path) -> FlightLog:
    """A ``t,x,y,z,qx,qy,qz,qw`` pose log in the contract (z up)."""
    df = pd.read_csv(path)
    need = {"t", "x", "y", "z", "qx", "qy", "qz", "qw"}
    if not need <= set(df.columns):
        raise LogFormatError(f"{path}: not a mocap pose log (needs columns {sorted(need)})")
    x, y, z, w = (df[c].to_numpy(np.float64) for c in ("qx", "qy", "qz", "qw"))
    cols = {
        "t": df["t"].to_numpy(np.float64) - float(df["t"].iloc[0]),
        "truth_z": df["z"].to_numpy(np.float64),
        "x": df["x"].to_numpy(np.float64),
        "y": df["y"].to_numpy(np.float64),
        "roll": np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)),
        "pitch": np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0)),
    }
    return FlightLog(Path(path).stem, cols, source=f"mocap-pose:{path}")


FORMATS = {"neural-fly": neural_fly, "mocap-pose": mocap_pose}


def main(argv: list[str]) -> None:
    if len(argv) != 3 or argv[0] not in FORMATS:
        raise SystemExit(
            f"usage: python -m simgap.public_logs {{{'|'.join(FORMATS)}}} IN OUT"
        )
    log = FORMATS[argv[0]](argv[1])
    write_log(log, argv[2])
    print(f"{argv[2]}: {log.n} rows, {log.duration_s:.1f} s, columns {', '.join(log.columns)}")


if __name__ == "__main__":
    main(sys.argv[1:])
