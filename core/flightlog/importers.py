"""Flight logs from MAVLink .tlog (pymavlink) and PX4 .ulg (pyulog) into the contract.

Each source message field becomes a contract column (NED/FRD converted to z-up/FLU here:
z, vz, pitch and y change sign; IMU z specific force too). The streams arrive at their own
rates; they are put on one uniform grid (the rate of the fastest stream, at most 200 Hz) by a
zero-order hold, which never looks ahead, starting when every present stream has a sample.
Streams that never appear are absent columns.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from core.flightlog.contract import LogFormatError
from core.flightlog.notes import NOTE_COLUMNS

MAX_GRID_RATE_HZ = 200.0
Series = tuple[list[float], list[float]]
MOTOR_MEAN = "control[*]"

# message type -> [(contract column, getter)]
TLOG_FIELDS: Mapping[str, tuple[tuple[str, Callable[[Any], float]], ...]] = {
    "LOCAL_POSITION_NED": (
        ("alt", lambda m: -m.z),
        ("vz", lambda m: -m.vz),
        ("x", lambda m: m.x),
        ("y", lambda m: -m.y),
    ),
    "ATTITUDE": (("roll", lambda m: m.roll), ("pitch", lambda m: -m.pitch)),
    "HIGHRES_IMU": (("az", lambda m: -m.zacc),),
    "SET_POSITION_TARGET_LOCAL_NED": (("vz_cmd", lambda m: -m.vz),),
    "ATTITUDE_TARGET": (("thrust_cmd", lambda m: m.thrust),),
    "VISION_POSITION_ESTIMATE": (("z_vision", lambda m: -m.z),),
    "SIM_STATE": (("truth_vz", lambda m: -m.vd),),
}
"""SIM_STATE's altitude is AMSL; truth_z is it minus HOME_POSITION's altitude."""


def _note_name(raw: str | bytes) -> str:
    name = raw.decode(errors="replace") if isinstance(raw, bytes) else raw
    return name.rstrip("\x00")


def _boot_time_s(msg: Any) -> float | None:
    for name, scale in (("time_boot_ms", 1e-3), ("time_usec", 1e-6)):
        value = getattr(msg, name, None)
        if value:
            return float(value) * scale
    return None


def import_tlog(path: str | Path) -> pd.DataFrame:
    """A .tlog (as written by MAVProxy/QGroundControl/``gcs.link.tlog``) as a contract table.

    Time is the autopilot's boot time where the message has it; messages without one are
    placed by their receive time relative to the last message that had one. NAMED_VALUE_FLOAT
    notes written by ``gcs fly`` (``gcs.record.tlog_notes``: z_ref, z_vision, fault flag, J) and
    the SITL's ALT_DELTA fault truth become their contract columns.
    """
    from pymavlink import mavutil

    p = Path(path)
    try:
        conn = mavutil.mavlink_connection(str(p), dialect="common")
    except Exception as err:  # pymavlink raises bare Exceptions for unreadable files
        raise LogFormatError(f"{p}: cannot open as a MAVLink log: {err}") from None
    series: dict[str, Series] = {}
    home_alt_m: float | None = None
    truth_alt: Series = ([], [])
    anchor: tuple[float, float] | None = None  # (receive time, boot time)
    types = [*TLOG_FIELDS, "HOME_POSITION", "NAMED_VALUE_FLOAT"]
    while True:
        msg = conn.recv_match(type=types)
        if msg is None:
            break
        kind = msg.get_type()
        if kind == "BAD_DATA":
            continue
        if kind == "HOME_POSITION":
            home_alt_m = msg.altitude * 1e-3
            continue
        wall = float(getattr(msg, "_timestamp", 0.0))
        boot = _boot_time_s(msg)
        if boot is not None:
            anchor = (wall, boot)
        elif anchor is not None:
            boot = anchor[1] + (wall - anchor[0])
        else:
            continue
        if kind == "NAMED_VALUE_FLOAT":
            column = NOTE_COLUMNS.get(_note_name(msg.name))
            if column is not None:
                ts, vs = series.setdefault(column, ([], []))
                ts.append(boot)
                vs.append(float(msg.value))
            continue
        if kind == "SIM_STATE":
            truth_alt[0].append(boot)
            truth_alt[1].append(float(msg.alt))
        for column, get in TLOG_FIELDS[kind]:
            ts, vs = series.setdefault(column, ([], []))
            ts.append(boot)
            vs.append(float(get(msg)))
    conn.close()
    if truth_alt[0] and home_alt_m is not None:
        series["truth_z"] = (truth_alt[0], [a - home_alt_m for a in truth_alt[1]])
    if not series:
        raise LogFormatError(f"{p}: no usable MAVLink messages ({', '.join(TLOG_FIELDS)})")
    return resample_hold(series, str(p))


def _quat_roll_pitch(
    q0: np.ndarray, q1: np.ndarray, q2: np.ndarray, q3: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Roll and pitch [rad] (ZYX) of unit quaternions [w, x, y, z], elementwise."""
    roll = np.arctan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2))
    pitch = np.arcsin(np.clip(2.0 * (q0 * q2 - q3 * q1), -1.0, 1.0))
    return roll, pitch


# contract column -> candidates (topic, field, sign, meaning) in order of preference
ULOG_CANDIDATES: Mapping[str, tuple[tuple[str, str, float, str], ...]] = {
    "alt": (("vehicle_local_position", "z", -1.0, "EKF2 local height"),),
    "vz": (("vehicle_local_position", "vz", -1.0, "EKF2 vertical speed"),),
    "x": (("vehicle_local_position", "x", 1.0, "EKF2 north"),),
    "y": (("vehicle_local_position", "y", -1.0, "EKF2 east (-> y left)"),),
    "az": (("sensor_combined", "accelerometer_m_s2[2]", -1.0, "IMU z specific force (FRD)"),),
    "z_ref": (("vehicle_local_position_setpoint", "z", -1.0, "position setpoint"),),
    "vz_cmd": (("vehicle_local_position_setpoint", "vz", -1.0, "velocity setpoint"),),
    "thrust_cmd": (
        ("vehicle_thrust_setpoint", "xyz[2]", -1.0, "collective thrust setpoint 0-1"),
        ("actuator_motors", MOTOR_MEAN, 1.0, "mean of the motor commands 0-1"),
    ),
    "z_vision": (("vehicle_visual_odometry", "position[2]", -1.0, "visual odometry (NED)"),),
    "truth_z": (
        ("vehicle_local_position_groundtruth", "z", -1.0, "simulator ground truth"),
        ("vehicle_mocap_odometry", "position[2]", -1.0, "motion capture (NED)"),
    ),
    "truth_vz": (
        ("vehicle_local_position_groundtruth", "vz", -1.0, "simulator ground truth"),
        ("vehicle_mocap_odometry", "velocity[2]", -1.0, "motion capture (NED)"),
    ),
}
ULOG_ALSO: tuple[tuple[str, str, str], ...] = (
    ("distance_sensor", "current_distance", "rangefinder distance"),
)
"""Named in the provenance when present, not chosen (choose with --map column=topic.field)."""


def _ulog_values(data: Mapping[str, np.ndarray], fld: str) -> np.ndarray | None:
    if fld == MOTOR_MEAN:
        motors = [data[f"control[{i}]"] for i in range(8) if f"control[{i}]" in data]
        return np.nanmean(np.vstack(motors), axis=0) if motors else None
    return data[fld].astype(np.float64) if fld in data else None


def import_ulog(path: str | Path, column_map: Mapping[str, str] | None = None) -> pd.DataFrame:
    """A PX4 .ulg as a contract table (``ULOG_CANDIDATES`` + vehicle_attitude); each column
    from the first candidate the log holds, ``attrs["columns_from"]`` says which. ``column_map``
    (contract column -> ``topic.field``, NED fields negated by the user's own sign) overrides."""
    from pyulog import ULog

    p = Path(path)
    candidates = dict(ULOG_CANDIDATES)
    for column, text in (column_map or {}).items():
        topic, _, fld = text.partition(".")
        if not topic or not fld:
            raise LogFormatError(f"--map source {text!r} must look like topic.field")
        candidates[column] = ((topic, fld, 1.0, "chosen with --map"),)
    topics = {c[0] for cands in candidates.values() for c in cands}
    topics |= {a[0] for a in ULOG_ALSO} | {"vehicle_attitude"}
    try:
        ulog = ULog(str(p), sorted(topics))
    except Exception as err:  # pyulog raises several kinds for a bad file
        raise LogFormatError(f"{p}: cannot read as a PX4 ULog: {err}") from None
    data: dict[str, Mapping[str, np.ndarray]] = {}
    for d in ulog.data_list:
        if d.multi_id != 0 or "timestamp" not in d.data:  # a mangled format (found by fuzzing)
            continue
        data[d.name] = d.data
    series: dict[str, Series] = {}
    columns_from: dict[str, str] = {}
    for column, cands in candidates.items():
        for topic, fld, sign, meaning in cands:
            values = _ulog_values(data[topic], fld) if topic in data else None
            if values is None:
                continue
            t = data[topic]["timestamp"].astype(np.float64) * 1e-6
            series[column] = (t.tolist(), (sign * values).tolist())
            columns_from[column] = f"{topic}.{fld} ({meaning})"
            break
    att = data.get("vehicle_attitude")
    if att is not None and all(f"q[{i}]" in att for i in range(4)):
        t = att["timestamp"].astype(np.float64) * 1e-6
        roll, pitch = _quat_roll_pitch(*(att[f"q[{i}]"].astype(np.float64) for i in range(4)))
        series["roll"] = (t.tolist(), roll.tolist())
        series["pitch"] = (t.tolist(), (-pitch).tolist())
        columns_from["roll"] = columns_from["pitch"] = "vehicle_attitude.q (FRD -> FLU)"
    unused = [f"{tp}.{f} ({m})" for tp, f, m in ULOG_ALSO if tp in data and f in data[tp]]
    if unused:
        columns_from["unused"] = ", ".join(unused) + " (choose with --map column=topic.field)"
    columns_from["truth"] = columns_from.get(
        "truth_z", "none in the log (no ground truth / mocap): heights from the estimator"
    )
    if not series:
        raise LogFormatError(f"{p}: no usable ULog topics ({', '.join(sorted(topics))})")
    frame = resample_hold(series, str(p))
    frame.attrs["columns_from"] = columns_from
    return frame


def resample_hold(series: Mapping[str, Series], source: str) -> pd.DataFrame:
    """Streams on one uniform grid by zero-order hold (the newest sample at or before each t)."""
    rates = []
    for ts, _ in series.values():
        if len(ts) > 1:
            rates.append(1.0 / max(float(np.median(np.diff(ts))), 1e-6))
    rate = min(max(rates, default=1.0), MAX_GRID_RATE_HZ)
    start = max(ts[0] for ts, _ in series.values())
    stop = max(ts[-1] for ts, _ in series.values())
    if not stop > start:
        raise LogFormatError(f"{source}: the streams do not overlap in time")
    grid = np.arange(start, stop + 0.5 / rate, 1.0 / rate)
    out: dict[str, np.ndarray] = {"t": grid - grid[0]}
    for column, (ts, vs) in series.items():
        t = np.asarray(ts)
        v = np.asarray(vs)
        order = np.argsort(t, kind="stable")
        t, v = t[order], v[order]
        idx = np.searchsorted(t, grid, side="right") - 1
        out[column] = np.where(idx >= 0, v[np.maximum(idx, 0)], math.nan)
    return pd.DataFrame(out)
