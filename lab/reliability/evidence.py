"""What a chaos flight left behind, read back for its record: setpoint delivery gaps (seen by
the proxy), the SITL's own log (failsafes, landing, its wall-to-simulation time map) and the
GCS's .tlog (frames that arrived complete, ground-truth descent speed)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mav

from core.mavlink.encodings import packet_message_id as message_id
from gcs.frames.reassembler import FrameReassembler
from gcs.record.tlog_notes import FRAME_JPEG_NOTE
from lab.chaos.proxy import TO_VEHICLE

SETPOINT_ID = mav.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED
_SITL_LINE = re.compile(r"^(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3}) sitl \w+ t=([\d.]+) (.*)$")


@dataclass
class SetpointGaps:
    """A proxy observer of the velocity setpoints delivered to the vehicle: how many, and the
    gaps between them [proxy s] longer than ``longer_than_s``, counted as they happen (a soak's
    instrument must not grow the memory it measures)."""

    longer_than_s: float
    delivered: int = 0
    long_gaps: int = 0
    max_gap_s: float = math.nan
    _last_s: float | None = None

    def __call__(self, direction: str, datagram: bytes, t_s: float) -> None:
        if direction != TO_VEHICLE or message_id(datagram) != SETPOINT_ID:
            return
        if self._last_s is not None:
            gap = t_s - self._last_s
            self.long_gaps += gap > self.longer_than_s
            self.max_gap_s = gap if math.isnan(self.max_gap_s) else max(self.max_gap_s, gap)
        self.delivered += 1
        self._last_s = t_s


@dataclass(frozen=True, slots=True)
class SitlEvent:
    unix_s: float
    sim_s: float
    text: str


def read_sitl_log(path: Path) -> list[SitlEvent]:
    """Event lines (``t=... text``) of the SITL's log with their wall and simulation times."""
    if not path.is_file():
        return []
    out = []
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        m = _SITL_LINE.match(line)
        if m is not None:
            stamp = datetime.strptime(m.group(1), "%Y-%m-%d %H:%M:%S,%f").timestamp()
            out.append(SitlEvent(stamp, float(m.group(2)), m.group(3)))
    return out


def sim_time_of(events: list[SitlEvent], unix_s: float, speed: float) -> float | None:
    """The SITL's simulation time at wall time ``unix_s``: interpolated between its log lines
    around it, beyond the first or last line extrapolated at ``speed``. (A loaded SITL falls
    behind its speed factor and re-anchors its clock, so no single offset fits a whole log.)"""
    if not events:
        return None
    pairs = sorted((e.unix_s, e.sim_s) for e in events)
    wall = np.array([u for u, _ in pairs])
    sim = np.array([t for _, t in pairs])
    if unix_s <= wall[0]:
        return float(sim[0] + speed * (unix_s - wall[0]))
    if unix_s >= wall[-1]:
        return float(sim[-1] + speed * (unix_s - wall[-1]))
    return float(np.interp(unix_s, wall, sim))


NEAR_GROUND_M = 0.3
"""Below this height (ground truth) a descent is a touchdown: its speed is the impact speed."""


@dataclass(frozen=True, slots=True)
class TlogEvidence:
    frames_complete: int
    touchdown_descent_m_s: float  # fastest ground-truth descent below NEAR_GROUND_M
    final_height_m: float | None
    packets: int


def read_tlog(path: Path) -> TlogEvidence:
    """Reassemble the frames recorded in a .tlog (or count its pointers to the side file's:
    ``record.images: side_file``, the processed frames) and read the ground-truth descent."""
    from pymavlink import mavutil

    if not path.is_file() or path.stat().st_size == 0:
        return TlogEvidence(0, math.nan, None, 0)
    conn = mavutil.mavlink_connection(str(path), dialect="common")
    frames = FrameReassembler()
    completed = packets = 0
    descent = -math.inf
    home_alt_m: float | None = None
    last_alt_m: float | None = None
    types = ["CAMERA_TRIGGER", "DATA_TRANSMISSION_HANDSHAKE", "ENCAPSULATED_DATA"]
    types += ["SIM_STATE", "HOME_POSITION", "DEBUG_FLOAT_ARRAY"]
    try:
        while (msg := conn.recv_match(type=types)) is not None:
            packets += 1
            kind = msg.get_type()
            if kind == "SIM_STATE":
                last_alt_m = float(msg.alt)
                low = home_alt_m is not None and last_alt_m - home_alt_m < NEAR_GROUND_M
                if low and msg.vd > 0.0:  # descending near the ground (NED: vd > 0)
                    descent = max(descent, float(msg.vd))
            elif kind == "HOME_POSITION":
                home_alt_m = msg.altitude * 1e-3
            elif kind == "DEBUG_FLOAT_ARRAY":
                completed += str(msg.name).rstrip("\x00") == FRAME_JPEG_NOTE  # side file
            elif frames.feed(msg) is not None:
                completed += 1
    finally:
        conn.close()
    height = None if home_alt_m is None or last_alt_m is None else last_alt_m - home_alt_m
    descent = descent if math.isfinite(descent) else math.nan
    return TlogEvidence(completed, descent, height, packets)
