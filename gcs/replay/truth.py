"""Scoring truth for a replayed flight: the simulator's SIM_STATE, motion capture recorded in the
.tlog (ATT_POS_MOCAP or VISION_POSITION_ESTIMATE, local NED), or a motion-capture CSV.

A :class:`TruthTrack` is positions in the world frame of the flight log (z up, metres; z is the
height above the floor when the capture volume's origin is on the floor) against the vehicle's
clock, with a label that every score measured against it carries.

CSV format: a header with ``t`` (vehicle time [s], the clock of flight.csv's ``t``: align the
capture system's clock to it first) and ``x``, ``y``, ``z`` [m], world frame z up.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from gcs.app.live_state import Truth
from gcs.link.messages import position_world_m

MOCAP_MESSAGES = ("ATT_POS_MOCAP", "VISION_POSITION_ESTIMATE")


class TruthError(ValueError):
    """A truth source that cannot be used (the message names it and why)."""


@dataclass(frozen=True, slots=True)
class TruthTrack:
    """Positions ``pos_m`` (N, 3) at vehicle times ``t_s`` (N,), increasing; ``label`` says
    what they are."""

    label: str
    t_s: np.ndarray
    pos_m: np.ndarray

    def at(self, t_s: float) -> Truth | None:
        """Linear interpolation at ``t_s`` [s]; None outside the track."""
        t = self.t_s
        if len(t) < 2 or not t[0] <= t_s <= t[-1]:
            return None
        i = int(np.clip(np.searchsorted(t, t_s), 1, len(t) - 1))
        w = (t_s - t[i - 1]) / (t[i] - t[i - 1])
        pos = (1.0 - w) * self.pos_m[i - 1] + w * self.pos_m[i]
        vel = (self.pos_m[i] - self.pos_m[i - 1]) / (t[i] - t[i - 1])
        return Truth(t_s=t_s, pos_m=pos, vel_m_s=vel)


def _track(label: str, t_s: list[float] | np.ndarray, pos_m: Any, source: str) -> TruthTrack:
    t = np.asarray(t_s, dtype=np.float64)
    pos = np.asarray(pos_m, dtype=np.float64).reshape(-1, 3)
    keep = np.isfinite(t) & np.isfinite(pos).all(axis=1)
    t, pos = t[keep], pos[keep]
    order = np.argsort(t, kind="stable")
    t, pos = t[order], pos[order]
    unique = np.concatenate(([True], np.diff(t) > 0))
    if unique.sum() < 2:
        raise TruthError(f"{source}: fewer than 2 usable truth samples")
    return TruthTrack(label, t[unique], pos[unique])


class ClockMap:
    """Wall clock of the .tlog's receive stamps -> vehicle time, from vehicle messages that
    carry their boot time (the newest pair before each sample, as ``gcs convert`` does)."""

    def __init__(self) -> None:
        self._wall: list[float] = []
        self._vehicle: list[float] = []

    def observe(self, wall_s: float, vehicle_s: float) -> None:
        self._wall.append(wall_s)
        self._vehicle.append(vehicle_s)

    def vehicle_time(self, wall_s: np.ndarray) -> np.ndarray:
        if not self._wall:
            return np.full(len(wall_s), np.nan)
        w, v = np.asarray(self._wall), np.asarray(self._vehicle)
        i = np.clip(np.searchsorted(w, wall_s, side="right") - 1, 0, len(w) - 1)
        return v[i] + (wall_s - w[i])


def mocap_from_tlog(path: Path, kind: str, vehicle_system: int) -> TruthTrack:
    """The ``kind`` (ATT_POS_MOCAP or VISION_POSITION_ESTIMATE) messages of ``path`` as truth,
    timed by their receive stamps mapped to the vehicle's clock."""
    from pymavlink import mavutil

    if kind not in MOCAP_MESSAGES:
        raise TruthError(f"unknown motion-capture message {kind!r}; one of {MOCAP_MESSAGES}")
    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    clock = ClockMap()
    wall, pos = [], []
    while (msg := conn.recv_match(type=[kind, "ATTITUDE"])) is not None:
        if msg.get_type() == "ATTITUDE":
            if msg.get_srcSystem() == vehicle_system:
                clock.observe(float(msg._timestamp), msg.time_boot_ms * 1e-3)
            continue
        wall.append(float(msg._timestamp))
        pos.append(position_world_m(msg))
    conn.close()
    if not wall:
        raise TruthError(f"{path}: no {kind} messages (motion capture) in the .tlog")
    t = clock.vehicle_time(np.asarray(wall))
    return _track(f"motion capture ({kind} in the .tlog)", t, pos, str(path))


def truth_from_csv(path: Path) -> TruthTrack:
    """A motion-capture CSV (see the module) as truth."""
    try:
        df = pd.read_csv(path)
    except (OSError, ValueError) as err:
        raise TruthError(f"{path}: cannot read the truth CSV: {err}") from None
    missing = [c for c in ("t", "x", "y", "z") if c not in df.columns]
    if missing:
        raise TruthError(
            f"{path}: a truth CSV needs columns t, x, y, z (missing {', '.join(missing)})"
        )
    cols = df[["t", "x", "y", "z"]].apply(pd.to_numeric, errors="coerce").to_numpy()
    return _track(f"motion capture CSV {path.name}", cols[:, 0], cols[:, 1:], str(path))
