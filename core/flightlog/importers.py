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


def _quat_roll_pitch(q0: np.ndarray, q1: np.ndarray, q2: np.ndarray, q3: np.ndarray):
    roll = np.arctan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2))
    pitch = np.arcsin(np.clip(2.0 * (q0 * q2 - q3 * q1), -1.0, 1.0))
    return roll, pitch


# topic -> [(contract column, field, sign)]
ULOG_FIELDS: Mapping[str, tuple[tuple[str, str, float], ...]] = {
    "vehicle_local_position": (
        ("alt", "z", -1.0),
        ("vz", "vz", -1.0),
        ("x", "x", 1.0),
        ("y", "y", -1.0),
    ),
    "sensor_combined": (("az", "accelerometer_m_s2[2]", -1.0),),
    "vehicle_local_position_setpoint": (("z_ref", "z", -1.0), ("vz_cmd", "vz", -1.0)),
    "vehicle_thrust_setpoint": (("thrust_cmd", "xyz[2]", -1.0),),
    "vehicle_visual_odometry": (("z_vision", "position[2]", -1.0),),
    "vehicle_local_position_groundtruth": (("truth_z", "z", -1.0), ("truth_vz", "vz", -1.0)),
}


def import_ulog(path: str | Path) -> pd.DataFrame:
    """A PX4 .ulg as a contract table (topics in ``ULOG_FIELDS`` + vehicle_attitude)."""
    from pyulog import ULog

    p = Path(path)
    try:
        ulog = ULog(str(p), [*ULOG_FIELDS, "vehicle_attitude"])
    except Exception as err:  # pyulog raises several kinds for a bad file
        raise LogFormatError(f"{p}: cannot read as a PX4 ULog: {err}") from None
    series: dict[str, Series] = {}
    for d in ulog.data_list:
        if d.multi_id != 0 or "timestamp" not in d.data:  # a mangled format (found by fuzzing)
            continue
        t = d.data["timestamp"].astype(np.float64) * 1e-6
        if d.name == "vehicle_attitude":
            if not all(f"q[{i}]" in d.data for i in range(4)):
                continue
            q = [d.data[f"q[{i}]"].astype(np.float64) for i in range(4)]
            roll, pitch = _quat_roll_pitch(*q)
            series["roll"] = (t.tolist(), roll.tolist())
            series["pitch"] = (t.tolist(), (-pitch).tolist())
            continue
        for column, fld, sign in ULOG_FIELDS.get(d.name, ()):
            if fld in d.data:
                series[column] = (t.tolist(), (sign * d.data[fld].astype(np.float64)).tolist())
    if not series:
        raise LogFormatError(f"{p}: no usable ULog topics ({', '.join(ULOG_FIELDS)})")
    return resample_hold(series, str(p))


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
