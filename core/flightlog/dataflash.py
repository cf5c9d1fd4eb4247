"""ArduPilot DataFlash logs (.bin, read by pymavlink's DFReader) into the flight-log contract.

The importer picks each contract column itself, from a list of candidate message fields in
order of preference (the first the log holds wins), and records which it chose and which it
left (``frame.attrs["columns_from"]``: column -> "MSG.Field (what it is)"; printed by
``gcs diagnose`` and kept in its report and JSON). A user overrides a choice with
``--map column=MSG.Field`` (e.g. ``--map alt=RFND.Dist`` to judge the rangefinder, or
``alt=BARO.Alt``). Fields are converted to SI (the FMTU units of the log, else the units of
the message definitions cited below) and NED/FRD to z-up/FLU, as in
:mod:`core.flightlog.importers`.

Message definitions (ArduPilot master): CTUN ArduCopter/Log.cpp; RATE
libraries/AC_AttitudeControl/LogStructure.h (AOut = motors.get_throttle(), like CTUN.ThO);
XKF1 libraries/AP_NavEKF3/LogStructure.h; IMU libraries/AP_InertialSensor/LogStructure.h;
ATT libraries/AP_AHRS/LogStructure.h; BARO libraries/AP_Baro/LogStructure.h; RFND and SIM
libraries/AP_Logger/LogStructure.h; SIM2 (the SITL's true position and velocity, NED from
home) libraries/SITL/SIM_Aircraft.cpp; VISP libraries/AP_VisualOdom/LogStructure.h.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from core.flightlog.contract import LogFormatError
from core.flightlog.importers import Series, resample_hold


@dataclass(frozen=True, slots=True)
class Source:
    """One candidate for a contract column: ``message.field`` of instance ``instance``
    (None: any), times ``sign``, in ``unit`` when the log carries no FMTU units."""

    message: str
    field: str
    sign: float
    unit: str
    meaning: str
    instance: int | None = None

    @property
    def label(self) -> str:
        inst = "" if self.instance is None else f"[{self.instance}]"
        return f"{self.message}{inst}.{self.field}"


#: contract column -> candidates in order of preference
CANDIDATES: Mapping[str, tuple[Source, ...]] = {
    "thrust_cmd": (
        Source("RATE", "AOut", 1.0, "", "throttle output 0-1, motors.get_throttle()"),
        Source("CTUN", "ThO", 1.0, "", "throttle output 0-1, motors.get_throttle()"),
    ),
    "z_ref": (Source("CTUN", "DAlt", 1.0, "m", "position controller's target altitude"),),
    "vz_cmd": (Source("CTUN", "DCRt", 1.0, "cm/s", "desired climb rate"),),
    "alt": (
        Source("XKF1", "PD", -1.0, "m", "EKF3 core 0 height, the altitude the autopilot flies", 0),
        Source("NKF1", "PD", -1.0, "m", "EKF2 core 0 height", 0),
        Source("CTUN", "Alt", 1.0, "m", "inertial-navigation altitude"),
        Source("BARO", "Alt", 1.0, "m", "barometer 0 altitude", 0),
    ),
    "vz": (
        Source("XKF1", "VD", -1.0, "m/s", "EKF3 core 0 vertical speed", 0),
        Source("NKF1", "VD", -1.0, "m/s", "EKF2 core 0 vertical speed", 0),
        Source("CTUN", "CRt", 1.0, "cm/s", "inertial-navigation climb rate"),
    ),
    "z_vision": (Source("VISP", "PZ", -1.0, "m", "visual odometry position (NED)"),),
    "az": (Source("IMU", "AccZ", -1.0, "m/s/s", "IMU 0 z specific force (FRD)", 0),),
    "roll": (Source("ATT", "Roll", 1.0, "deg", "attitude roll"),),
    "pitch": (Source("ATT", "Pitch", -1.0, "deg", "attitude pitch (FRD -> FLU)"),),
    "x": (Source("XKF1", "PN", 1.0, "m", "EKF3 core 0 north", 0),),
    "y": (Source("XKF1", "PE", -1.0, "m", "EKF3 core 0 east (-> y left)", 0),),
    "truth_z": (Source("SIM2", "PD", -1.0, "m", "SITL true height above home"),),
    "truth_vz": (Source("SIM2", "VD", -1.0, "m/s", "SITL true vertical speed"),),
}
"""Not chosen by default but named in the provenance when present (choose with --map):
BARO.Alt (raw barometer), RFND.Dist (rangefinder), CTUN.SAlt (surface-tracking range)."""
ALSO_AVAILABLE: tuple[Source, ...] = (
    Source("BARO", "Alt", 1.0, "m", "barometer 0 altitude", 0),
    Source("RFND", "Dist", 1.0, "m", "rangefinder 0 distance", 0),
    Source("CTUN", "SAlt", 1.0, "m", "surface-tracking rangefinder altitude"),
)

SI_SCALE: Mapping[str, float] = {
    "": 1.0,
    "m": 1.0,
    "cm": 1e-2,
    "mm": 1e-3,
    "m/s": 1.0,
    "cm/s": 1e-2,
    "mm/s": 1e-3,
    "m/s/s": 1.0,
    "cm/s/s": 1e-2,
    "deg": math.pi / 180.0,
    "cdeg": math.pi / 18000.0,
    "rad": 1.0,
}
"""FMTU unit string -> factor to SI (angles to rad)."""
SPEC = re.compile(r"^([A-Z][A-Z0-9]{0,3})(?:\[(\d+)\])?\.(\w+)$")


def parse_source(text: str) -> Source:
    """``"RFND.Dist"`` / ``"BARO[1].Alt"`` -> a :class:`Source` (z-up sign guessed from the
    field: NED ``PD``/``VD``/``PZ``/``AccZ`` negated)."""
    m = SPEC.match(text.strip())
    if not m:
        raise LogFormatError(f"--map source {text!r} must look like MSG.Field or MSG[0].Field")
    message, inst, fld = m.group(1), m.group(2), m.group(3)
    sign = -1.0 if fld in ("PD", "VD", "PZ", "AccZ") else 1.0
    return Source(message, fld, sign, "", "chosen with --map", None if inst is None else int(inst))


def _key(s: Source) -> tuple[str, str, int | None]:
    return (s.message, s.field, s.instance)


def _instance(msg: Any) -> int | None:
    name = getattr(msg.fmt, "instance_field", None)
    if name is None:
        for fallback in ("C", "I", "Instance"):
            if fallback in msg.fmt.colhash:
                name = fallback
                break
    return None if name is None else int(getattr(msg, name))


def _scale(msg: Any, src: Source) -> float:
    unit = src.unit
    if msg.fmt.units is not None:
        logged = msg.fmt.get_unit(src.field)
        if logged in SI_SCALE:
            unit = logged
    return SI_SCALE.get(unit, 1.0)


REST_ALIGN_S = 1.0
"""The first second of the log (it starts at arming, on the ground) sets the datum offset."""
DATUM_COLUMNS = ("alt", "z_ref")
"""Heights in the EKF's datum (its origin: where the vehicle sat at boot)."""


def _align_datum(series: dict[str, Series], columns_from: dict[str, str]) -> None:
    """Put the EKF-datum heights on the truth's datum (SIM2: above home, i.e. the ground):
    the offset is the median of truth - alt over the first ``REST_ALIGN_S`` of the log, as
    ``gcs fly`` removes its altitude's datum offset. Said in ``columns_from``."""
    if "truth_z" not in series or "alt" not in series:
        return
    tt, zt = (np.asarray(v) for v in series["truth_z"])
    ta, za = (np.asarray(v) for v in series["alt"])
    t0 = max(tt[0], ta[0])
    window = ta <= t0 + REST_ALIGN_S
    if not window.any():
        return
    offset = float(np.median(np.interp(ta[window], tt, zt) - za[window]))
    for column in DATUM_COLUMNS:
        if column in series:
            ts, vs = series[column]
            series[column] = (ts, [v + offset for v in vs])
            columns_from[column] += f"; {offset:+.3f} m to the truth's datum (at rest, first 1 s)"


def import_dataflash(path: str | Path, column_map: Mapping[str, str] | None = None) -> pd.DataFrame:
    """A DataFlash .bin as a contract table; ``attrs["columns_from"]`` says what each column
    is. ``column_map`` (contract column -> ``MSG.Field``) overrides the automatic choice."""
    from pymavlink import DFReader

    p = Path(path)
    chosen_sources = {c: tuple(cands) for c, cands in CANDIDATES.items()}
    for column, text in (column_map or {}).items():
        chosen_sources[column] = (parse_source(text),)
    wanted = {s.message for cands in chosen_sources.values() for s in cands}
    wanted |= {s.message for s in ALSO_AVAILABLE}
    try:
        reader = DFReader.DFReader_binary(str(p), zero_time_base=True)
    except Exception as err:  # DFReader raises bare Exceptions for unreadable files
        raise LogFormatError(f"{p}: cannot open as an ArduPilot DataFlash log: {err}") from None
    raw: dict[tuple[str, str, int | None], Series] = {}
    sources = [s for cands in chosen_sources.values() for s in cands] + list(ALSO_AVAILABLE)
    by_message: dict[str, list[Source]] = {}
    for s in sources:
        by_message.setdefault(s.message, []).append(s)
    while True:
        try:
            msg = reader.recv_match(type=sorted(wanted))
        except Exception:  # a corrupt tail: keep what was read
            break
        if msg is None:
            break
        kind = msg.get_type()
        time_us = getattr(msg, "TimeUS", None)
        if time_us is None:
            continue
        inst = _instance(msg)
        for s in by_message.get(kind, ()):
            if s.instance is not None and inst is not None and inst != s.instance:
                continue
            value = getattr(msg, s.field, None)
            if value is None:
                continue
            ts, vs = raw.setdefault(_key(s), ([], []))
            ts.append(float(time_us) * 1e-6)
            vs.append(s.sign * float(value) * _scale(msg, s))
    reader.close()
    series: dict[str, Series] = {}
    columns_from: dict[str, str] = {}
    picked: set[str] = set()
    for column, cands in chosen_sources.items():
        present = [s for s in cands if len(raw.get(_key(s), ([],))[0]) > 1]
        if not present:
            continue
        pick = present[0]
        picked.add(pick.label)
        series[column] = raw[_key(pick)]
        left = [s.label for s in present[1:]]
        columns_from[column] = f"{pick.label} ({pick.meaning})" + (
            f"; also in the log: {', '.join(left)}" if left else ""
        )
    _align_datum(series, columns_from)
    unused = [s.label for s in ALSO_AVAILABLE if _key(s) in raw and s.label not in picked]
    if unused:
        columns_from["unused"] = ", ".join(unused) + " (choose with --map column=MSG.Field)"
    columns_from["truth"] = (
        columns_from["truth_z"].split(";")[0]
        if "truth_z" in columns_from
        else "none in the log (no SIM2 / motion capture): heights from the autopilot's estimate"
    )
    if not series:
        raise LogFormatError(
            f"{p}: no usable DataFlash messages ({', '.join(sorted(wanted))}); "
            "is it an ArduPilot .bin log?"
        )
    frame = resample_hold(series, str(p))
    frame.attrs["columns_from"] = columns_from
    return frame
