"""The flight-log contract (design.md) and loading of CSV / Parquet logs into it.

A log holds one row per sample; only ``t`` [s] is mandatory. Columns are SI, world frame z up:
``z_ref`` [m], ``vz_cmd`` [m/s], ``thrust_cmd`` [0-1], ``alt`` [m] (autopilot altitude, the
faulty y_r), ``vz`` [m/s] (y_i), ``z_vision`` [m] (y_v), ``az`` [m/s^2] (vertical specific
force, +g at rest), ``roll``, ``pitch`` [rad], ``x``, ``y`` [m], ``truth_z`` [m],
``truth_vz`` [m/s]. Rows with NaN in a kept column, rows whose time does not increase and a
truncated last line are dropped and counted, never fatal.

Frame: a file in NED/FRD (z down) is converted to z up, by ``LoadOptions.z_down`` or, when it
is None, detected (:func:`detect_z_down`): gravity's sign in ``az`` (+g in z up, -g in FRD at
rest or hover) or, without ``az``, the sign of the heights (a vehicle above the floor has
positive heights z up, negative z down). The log says which and why (``FlightLog.frame``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd

from core.flightlog.contract import LogFormatError
from core.flightlog.dataflash import import_dataflash
from core.flightlog.importers import import_tlog, import_ulog
from plugins.base import FloatArray

CONTRACT_COLUMNS: tuple[str, ...] = (
    "t",
    "z_ref",
    "vz_cmd",
    "thrust_cmd",
    "alt",
    "vz",
    "z_vision",
    "az",
    "roll",
    "pitch",
    "x",
    "y",
    "truth_z",
    "truth_vz",
)
NEGATED_WHEN_Z_DOWN: frozenset[str] = frozenset(
    {"z_ref", "vz_cmd", "alt", "vz", "z_vision", "az", "truth_z", "truth_vz", "y", "pitch"}
)
"""NED/FRD -> z-up/FLU: (x, y, z) -> (x, -y, -z); roll kept, pitch negated."""
ANGLE_COLUMNS: frozenset[str] = frozenset({"roll", "pitch"})
TIME_SCALE_S: dict[str, float] = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
SPARSE_COLUMN_FRACTION = 0.5
"""A column that is NaN in more than this fraction of rows is dropped (not its rows)."""

TimeUnit = Literal["s", "ms", "us"]
AngleUnit = Literal["rad", "deg"]


class MissingColumnsError(ValueError):
    """An analysis needs columns a log lacks; the message names the analysis and the columns."""


@dataclass(frozen=True, slots=True)
class LoadOptions:
    """How to turn a foreign file into the contract.

    column_map: contract name -> name in the file (``--map truth_z=z``); names: header for a
    header-less file; angles: unit of roll/pitch; z_down: the file is NED (z down), z up
    (False), or None: detect it (:func:`detect_z_down`); time_unit: unit of ``t``.
    """

    column_map: Mapping[str, str] = field(default_factory=dict)
    names: tuple[str, ...] | None = None
    angles: AngleUnit = "rad"
    z_down: bool | None = None
    time_unit: TimeUnit = "s"


@dataclass(frozen=True, slots=True)
class FlightLog:
    """One flight in the contract: column name -> float64 array, all of the same length.

    dropped_rows: rows removed while loading, by reason (``nan:<column>``, ``time``,
    ``truncated``); dropped_columns: columns removed because they were mostly NaN; frame: the
    file's vertical frame and how it was known (empty: z up as given); columns_from: for
    logs whose columns the importer chose (.bin, .ulg), column -> the source field and what it
    is, with "truth" (what the true height came from) and "unused" (fields left unchosen).
    """

    name: str
    columns: Mapping[str, FloatArray]
    source: str = ""
    dropped_rows: Mapping[str, int] = field(default_factory=dict)
    dropped_columns: tuple[str, ...] = ()
    frame: str = ""
    columns_from: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if "t" not in self.columns:
            raise MissingColumnsError(f"{self.name}: a flight log needs the column 't'")
        n = len(self.columns["t"])
        bad = [k for k, v in self.columns.items() if len(v) != n]
        if bad:
            raise LogFormatError(f"{self.name}: columns {bad} do not have {n} rows like 't'")

    def __getitem__(self, column: str) -> FloatArray:
        return self.columns[column]

    def has(self, *columns: str) -> bool:
        return all(c in self.columns for c in columns)

    @property
    def n(self) -> int:
        return len(self.columns["t"])

    @property
    def duration_s(self) -> float:
        t = self.columns["t"]
        return float(t[-1] - t[0]) if len(t) > 1 else 0.0

    def require(self, analysis: str, *columns: str) -> None:
        """Raise :class:`MissingColumnsError` naming ``analysis`` unless every column exists."""
        missing = [c for c in columns if c not in self.columns]
        if missing:
            raise MissingColumnsError(
                f"{self.name}: the {analysis} needs column(s) {', '.join(missing)}; "
                f"the log has {', '.join(self.columns)} "
                "(map foreign names with --map contract=name)"
            )

    def with_columns(self, **columns: FloatArray) -> FlightLog:
        """A copy with columns added or replaced."""
        return replace(self, columns={**self.columns, **columns})

    def dropped_summary(self) -> str:
        """One line: what was dropped while loading (empty if nothing)."""
        parts = [f"{n} row(s) ({why})" for why, n in self.dropped_rows.items() if n]
        parts += [f"column {c} (mostly NaN)" for c in self.dropped_columns]
        return f"{self.name}: dropped " + ", ".join(parts) if parts else ""


def parse_column_map(text: str | None) -> dict[str, str]:
    """``"truth_z=z,thrust_cmd=thrust_command"`` -> {"truth_z": "z", ...}; checks the names."""
    if not text:
        return {}
    mapping: dict[str, str] = {}
    for item in text.split(","):
        if not item.strip():
            continue
        contract, sep, source = (s.strip() for s in item.partition("="))
        if not sep or not contract or not source:
            raise ValueError(f"--map item {item!r} must look like contract_name=file_name")
        if contract not in CONTRACT_COLUMNS:
            raise ValueError(
                f"--map: {contract!r} is not a contract column; "
                f"choose from {', '.join(CONTRACT_COLUMNS)}"
            )
        mapping[contract] = source
    return mapping


def parse_names(text: str | None) -> tuple[str, ...] | None:
    """``"t,alt,truth_z"`` -> ("t", "alt", "truth_z") for header-less files."""
    if not text:
        return None
    names = tuple(s.strip() for s in text.split(","))
    if any(not s for s in names) or len(set(names)) != len(names):
        raise ValueError(f"--names {text!r} must be distinct, non-empty, comma-separated names")
    return names


def read_table(path: Path, options: LoadOptions) -> tuple[pd.DataFrame, int]:
    """The raw table of a CSV or Parquet file and the number of truncated lines dropped."""
    suffix = path.suffix.lower()
    if suffix in (".parquet", ".pq"):
        return pd.read_parquet(path), 0
    if suffix not in (".csv", ".txt", ".tsv", ""):
        raise LogFormatError(
            f"{path}: unknown log format {suffix!r} (csv, parquet, tlog, ulg, bin)"
        )
    text = path.read_text(encoding="utf-8", errors="replace")
    truncated = 0
    if text and not text.endswith("\n"):
        text, _, last = text.rpartition("\n")
        expected = _field_count(text)
        if expected is not None and _field_count(last) == expected and _all_numeric(last):
            text = text + "\n" + last  # a complete last line merely lacks its newline
        else:
            truncated = 1
    from io import StringIO

    sep = "\t" if suffix == ".tsv" else ","
    try:
        frame = pd.read_csv(
            StringIO(text),
            sep=sep,
            header=None if options.names else "infer",
            names=list(options.names) if options.names else None,
            skipinitialspace=True,
            on_bad_lines="skip",
        )
    except pd.errors.EmptyDataError:
        raise LogFormatError(f"{path}: the file holds no table") from None
    except pd.errors.ParserError as err:  # e.g. an unterminated quote (found by fuzzing)
        raise LogFormatError(f"{path}: not a readable table: {err}") from None
    return frame, truncated


def _field_count(text: str) -> int | None:
    first = text.splitlines()[0] if text else ""
    return first.count(",") + 1 if first else None


def _all_numeric(line: str) -> bool:
    try:
        [float(v) for v in line.split(",")]
    except ValueError:
        return False
    return True


def to_contract(
    frame: pd.DataFrame, name: str, options: LoadOptions, source: str = "", truncated: int = 0
) -> FlightLog:
    """Map, convert units and frames, drop bad rows (counted): the contract ``FlightLog``."""
    frame = frame.rename(columns=lambda c: str(c).strip())
    missing_sources = [s for s in options.column_map.values() if s not in frame.columns]
    if missing_sources:
        raise LogFormatError(
            f"{source or name}: --map names column(s) {missing_sources} that the file lacks; "
            f"it has {', '.join(map(str, frame.columns))}"
        )
    reverse = {src: dst for dst, src in options.column_map.items()}
    mapped = {reverse.get(c, c): c for c in frame.columns}
    kept = [c for c in CONTRACT_COLUMNS if c in mapped]
    if "t" not in kept:
        raise MissingColumnsError(
            f"{source or name}: a flight log needs a time column 't'; the file has "
            f"{', '.join(map(str, frame.columns))} (use --map t=<name>, or --names)"
        )
    values = {
        c: pd.to_numeric(frame[mapped[c]], errors="coerce").to_numpy(np.float64) for c in kept
    }
    n_rows = len(values["t"])
    dropped_columns = tuple(
        c
        for c in kept
        if c != "t" and n_rows and np.isnan(values[c]).mean() > SPARSE_COLUMN_FRACTION
    )
    for c in dropped_columns:
        del values[c]
    dropped: dict[str, int] = {"truncated": truncated}
    keep = np.ones(n_rows, dtype=bool)
    for c, v in values.items():
        bad = np.isnan(v) & keep
        dropped[f"nan:{c}"] = int(bad.sum())
        keep &= ~np.isnan(v)
    values = {c: v[keep] for c, v in values.items()}
    values["t"] = values["t"] * TIME_SCALE_S[options.time_unit]
    increasing = _strictly_increasing_mask(values["t"])
    dropped["time"] = int((~increasing).sum())
    values = {c: v[increasing] for c, v in values.items()}
    if options.angles == "deg":
        for c in ANGLE_COLUMNS & values.keys():
            values[c] = np.deg2rad(values[c])
    if len(values["t"]) < 2:
        raise LogFormatError(f"{source or name}: fewer than 2 usable rows after dropping bad ones")
    if options.z_down is None:
        z_down, frame, drop_az = detect_z_down(values)
        if drop_az:
            del values["az"]
    else:
        z_down, frame = options.z_down, ("NED (z down), as given" if options.z_down else "")
    if z_down:
        for c in NEGATED_WHEN_Z_DOWN & values.keys():
            values[c] = -values[c]
    return FlightLog(
        name,
        values,
        source,
        {k: v for k, v in dropped.items() if v},
        dropped_columns,
        frame,
    )


HEIGHT_COLUMNS = ("truth_z", "alt", "z_vision", "z_ref")
GRAVITY_VOTE_M_S2 = 2.0
"""|median az| above this is gravity's sign, whatever the vehicle does (hover: +-9.8)."""
HEIGHT_VOTE_M = 0.05
"""|median height| above this tells the frame; within it (a log mostly on the ground, a
barometer zeroed there) it tells nothing."""


def detect_z_down(values: Mapping[str, FloatArray]) -> tuple[bool, str, bool]:
    """(z down?, how it was known, leave az out?) from the file's own columns, before any
    conversion.

    ``az`` (vertical specific force) holds gravity: its median is about +g z up and -g in FRD
    while the vehicle rests or hovers. The first height column whose median is clear of zero
    tells too: a vehicle above the floor has a positive median height z up, a negative one z
    down. When they disagree (an IMU logged in its own frame next to z-up positions), the
    heights decide and az is to be left out; when neither tells, z up.
    """
    gravity: tuple[bool, str] | None = None
    if "az" in values and len(values["az"]):
        med = float(np.median(values["az"]))
        if abs(med) > GRAVITY_VOTE_M_S2:
            gravity = (med < 0.0, f"az median {med:+.1f} m/s^2")
    height: tuple[bool, str] | None = None
    for c in HEIGHT_COLUMNS:
        if c in values and len(values[c]) and abs(float(np.median(values[c]))) > HEIGHT_VOTE_M:
            med = float(np.median(values[c]))
            height = (med < 0.0, f"{c} median {med:+.2f} m")
            break
    if gravity and height and gravity[0] != height[0]:
        frame = "z down" if height[0] else "z up"
        return height[0], f"{frame}: az left out, its {gravity[1]} disagrees with {height[1]}", True
    votes = [v for v in (gravity, height) if v is not None]
    if not votes or not votes[0][0]:
        return False, "", False
    return True, f"NED (z down), detected from {votes[0][1]}; converted to z up", False


def _strictly_increasing_mask(t: FloatArray) -> np.ndarray:
    """Keep a row only if its time exceeds every earlier kept time."""
    running_max = np.maximum.accumulate(np.concatenate(([-math.inf], t[:-1])))
    return t > running_max


def load_log(path: str | Path, options: LoadOptions | None = None) -> FlightLog:
    """Load one flight from CSV, Parquet, MAVLink .tlog, PX4 .ulg or ArduPilot DataFlash .bin
    into the contract (for .ulg / .bin ``options.column_map`` names source fields,
    ``alt=RFND.Dist``; the other options are for tables)."""
    p = Path(path)
    options = options or LoadOptions()
    if not p.is_file():
        raise LogFormatError(f"{p}: no such log file")
    suffix = p.suffix.lower()
    if suffix in (".tlog", ".ulg", ".bin"):
        if suffix == ".tlog":
            frame = import_tlog(p)
        elif suffix == ".ulg":
            frame = import_ulog(p, options.column_map)
        else:
            frame = import_dataflash(p, options.column_map)
        chosen = dict(frame.attrs.get("columns_from", {}))
        # importers already deliver SI, z up, seconds and contract names
        log = to_contract(frame, p.stem, LoadOptions(), str(p))
        return replace(log, columns_from=chosen)
    frame, truncated = read_table(p, options)
    return to_contract(frame, p.stem, options, str(p), truncated)


def load_logs(paths: Iterable[str | Path], options: LoadOptions | None = None) -> list[FlightLog]:
    """Load several flights; names are made unique (file stem, then a numeric suffix)."""
    logs: list[FlightLog] = []
    seen: set[str] = set()
    for path in paths:
        log = load_log(path, options)
        name, k = log.name, 1
        while name in seen:
            k += 1
            name = f"{log.name}-{k}"
        seen.add(name)
        logs.append(replace(log, name=name))
    return logs


def write_log(log: FlightLog, path: str | Path) -> None:
    """Write a log in the contract as CSV or Parquet (by suffix)."""
    p = Path(path)
    frame = pd.DataFrame({c: log.columns[c] for c in CONTRACT_COLUMNS if c in log.columns})
    if p.suffix.lower() in (".parquet", ".pq"):
        frame.to_parquet(p, index=False)
    else:
        frame.to_csv(p, index=False, float_format="%.9g")


def uniform_time(log: FlightLog, max_jitter: float = 0.01) -> FlightLog:
    """The log on a uniform time grid (median step), linearly interpolated if it was irregular.

    Smoothed differentiation and the bootstrap assume equal steps; a log whose steps vary by
    more than ``max_jitter`` (relative) is resampled, one that is already uniform is returned.
    """
    t = log["t"]
    dt = np.diff(t)
    step = float(np.median(dt))
    if np.all(np.abs(dt - step) <= max_jitter * step):
        return log
    grid = np.arange(t[0], t[-1] + 0.5 * step, step)
    cols = {c: np.interp(grid, t, v) for c, v in log.columns.items() if c != "t"}
    return replace(log, columns={"t": grid, **cols})
