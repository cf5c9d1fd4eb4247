"""The real-data case of the gap benchmark: the step runs of github:aurelappius/offboard.

A 1.5 kg PX4 quadrotor (rotor radius 0.12 m, arm 0.35 m) under Vicon, logs
``log/Cheeseman_test/{LOW,HIGH,CHEESEMAN}_0[1-5].csv`` at commit fcaa4cf (header-less, 17
columns, 50 Hz; angles in degrees; thrust command 0-1). The data has no licence: it is read
from a directory given at run time (``--real PATH`` or ``GEBRIDGE_OFFBOARD_LOGS``), never
copied into the repository.

The truths written down before running (from the logs' own readme and the flight plan):

- LOW (1.05 m -> 0.05 m, no compensation): ground-effect thrust, below z/R ~2-3.
- HIGH (2.1 m -> 1.1 m, z/R >= 9): no ground effect; what is left is a slow thrust drift
  (the hover command rises during the run).
- CHEESEMAN (LOW's steps with a Cheeseman-Bennett feed-forward on): a smaller ground-effect
  gap than LOW.

Each set is diagnosed train 01-02, test 03-05; the other two sets of the same vehicle are its
reference flights (cross-flight-set evidence, :mod:`simgap.evidence`). The thesis step
responses at HEAD (:data:`THESIS_SETS`) are a second group, judged the same way.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from simgap.logs import FlightLog, LoadOptions, load_logs
from simgap.pipeline import GapReport, after_for, diagnose
from simgap.vehicle import VehicleDescription

ENV_VAR = "GEBRIDGE_OFFBOARD_LOGS"
COLUMNS = (
    "t", "x", "y", "truth_z", "vx", "vy", "truth_vz", "roll", "pitch", "yaw", "wr", "wp", "wy",
    "roll_cmd", "pitch_cmd", "yaw_cmd", "thrust_cmd",
)  # fmt: skip
"""The 17 columns of the step runs, named in the flight-log contract where one exists."""
VEHICLE = VehicleDescription.of(mass_kg=1.5, rotor_radius_m=0.12, arm_length_m=0.35, n_rotors=4)
GE_FAMILY = "ground_effect_thrust"
NEAR_Z_OVER_R = 3.0
"""The ground-effect gap of a set is measured below this z/R (R = rotor radius)."""


@dataclass(frozen=True)
class RealSet:
    """One flight set, its runs, its reference sets, and what it should give."""

    name: str
    truth: str
    train: tuple[int, ...] = (1, 2)
    test: tuple[int, ...] = (3, 4, 5)
    references: tuple[str, ...] = ()


SETS = (
    RealSet("LOW", "ground_effect_thrust below z/R 3, test closure >= 0.60", references=(
        "HIGH", "CHEESEMAN")),
    RealSet("HIGH", "no ground-effect verdict (slow thrust drift)", references=(
        "LOW", "CHEESEMAN")),
    RealSet("CHEESEMAN", "a smaller ground-effect gap than LOW", references=("HIGH", "LOW")),
)  # fmt: skip
THESIS_SETS = (
    RealSet("NO_COMPENSATION", "ground_effect_thrust (weak: the lowest step is z/R 1.6)",
            test=(3,), references=("HIGH_ALTITUDE",)),
    RealSet("HIGH_ALTITUDE", "no ground-effect verdict", test=(3,),
            references=("NO_COMPENSATION",)),
    *(RealSet(c, "reported: its ground-effect gap against NO_COMPENSATION's", test=(3,),
              references=("HIGH_ALTITUDE",)) for c in ("CHEESEMAN", "HAYDEN", "SANCHEZ", "APPIUS")),
)  # fmt: skip
"""The thesis step responses (HEAD, ``thesis/logs_from_thesis/ModelValidationTrajectories/
StepReponse``): 1.2 m -> 0.2 m with five ground-effect compensators or none, three runs each."""
THESIS_SUBDIR = Path("thesis/logs_from_thesis/ModelValidationTrajectories/StepReponse")


def _find(raw: str | Path | None, subdirs: Sequence[Path], marker: str) -> Path | None:
    raw = raw if raw is not None else os.environ.get(ENV_VAR)
    if not raw:
        return None
    for root in str(raw).split(os.pathsep):
        for d in (Path(root), *(Path(root) / sub for sub in subdirs)):
            if (d / marker).is_file():
                return d
    return None


def logs_dir(path: str | Path | None = None) -> Path | None:
    """The step-run directory (commit fcaa4cf): ``path``, else $GEBRIDGE_OFFBOARD_LOGS (a
    list joined by ":" may hold both checkouts); the repository root or
    ``log/Cheeseman_test`` itself. None when absent."""
    return _find(path, (Path("log/Cheeseman_test"),), "LOW_01.csv")


def thesis_dir(path: str | Path | None = None) -> Path | None:
    """The thesis step-response directory (HEAD), found like :func:`logs_dir`."""
    return _find(path, (THESIS_SUBDIR,), "NO_COMPENSATION_01.csv")


def load_set(root: Path, name: str, runs: Sequence[int]) -> list[FlightLog]:
    """The runs ``name``_0k.csv of one set, in the flight-log contract."""
    options = LoadOptions(names=COLUMNS, angles="deg")
    return load_logs([root / f"{name}_{k:02d}.csv" for k in runs], options)


@dataclass(frozen=True)
class SetResult:
    """The diagnosis of one set and the numbers its truth is judged on."""

    set: RealSet
    report: GapReport
    near_gap_before: float
    """Test-flight dynamics gap (RMS, 0.25 s mean) below NEAR_Z_OVER_R [m/s^2]."""
    near_mean: float
    """Mean dynamics residual below NEAR_Z_OVER_R on the test flights [m/s^2]."""

    @property
    def verdict(self):  # type: ignore[no-untyped-def]
        return self.report.diagnosis.verdict

    @property
    def band(self) -> tuple[float, float] | None:
        for b in self.report.effect_bands:
            if b.channel == "dynamics":
                return b.band
        return None


def _near_gap(report: GapReport) -> tuple[float, float]:
    chs = report.channels_test.get("dynamics", ())
    if not chs:
        return 0.0, 0.0
    from simgap.where import gap_series

    fit = after_for("dynamics", report.diagnosis)
    window = fit.window_s if fit is not None else 0.25
    gaps = np.concatenate([gap_series(ch, None, window) for ch in chs])
    res = np.concatenate([ch.residual for ch in chs])
    zr = np.concatenate([ch.height_m for ch in chs]) / report.vehicle.airframe.rotor_radius_m
    near = zr < NEAR_Z_OVER_R
    if not near.any():
        return 0.0, 0.0
    return float(np.sqrt(np.mean(gaps[near] ** 2))), float(np.mean(res[near]))


def ge_ratio(report: GapReport, z_over_r: float) -> float | None:
    """T_IGE / T_OGE at ``z_over_r`` of the verdict's ground-effect model, as fitted (None when
    the verdict names none)."""
    from plugins.ground_effect import GROUND_EFFECTS
    from simgap.candidates import plugin_kwargs

    for fit in report.diagnosis.verdict.combination:
        for m in fit.members:
            if m.kind == "ground_effect":
                cls = GROUND_EFFECTS[m.effect]
                model = cls(**plugin_kwargs(cls, report.vehicle, fit.params))
                z = np.array([z_over_r * report.vehicle.airframe.rotor_radius_m])
                return float(model.thrust_ratio(z)[0])
    return None


def run_set(root: Path, s: RealSet, seed: int = 0) -> SetResult:
    """Diagnose one set on its train and test runs, with its reference sets' train runs."""
    train, test = load_set(root, s.name, s.train), load_set(root, s.name, s.test)
    refs = {name: load_set(root, name, (1, 2)) for name in s.references}
    report = diagnose(train, test, VEHICLE, seed, references=refs)
    gap, mean = _near_gap(report)
    return SetResult(s, report, gap, mean)


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f}"


HOVERING_FILE = Path("thesis/logs_from_thesis/DataCollectionTrajectories/HOVERING.csv")
RPM_REF = 10000.0
"""rpm scale of the thrust input: thrust ~ rpm^2, so (rpm / RPM_REF)^2 is linear in thrust
(the diagnoser fits the scale)."""
HOVERING_SPLIT_S = 83.0
"""HOVERING is one 170 s flight: its first half is the train flight, its second the test."""


def hovering_file(path: str | Path | None = None) -> Path | None:
    """HOVERING.csv of the thesis logs (HEAD), found like :func:`logs_dir`."""
    d = _find(path, (HOVERING_FILE.parent,), HOVERING_FILE.name)
    return None if d is None else d / HOVERING_FILE.name


def load_hovering(path: Path) -> tuple[FlightLog, FlightLog]:
    """HOVERING (25 columns: the 13 state columns, rpm 1-4, voltage 1-4, current 1-4) as two
    flights split at HOVERING_SPLIT_S, the thrust input the mean (rpm / RPM_REF)^2."""
    d = np.genfromtxt(path, delimiter=",")
    d = d[np.all(np.isfinite(d[:, :17]), axis=1)]
    d = d[np.concatenate(([True], np.diff(d[:, 0]) > 0))]
    t = d[:, 0]
    cols = {
        "t": t, "x": d[:, 1], "y": d[:, 2], "truth_z": d[:, 3], "truth_vz": d[:, 6],
        "roll": np.radians(d[:, 7]), "pitch": np.radians(d[:, 8]),
        "thrust_cmd": np.mean((d[:, 13:17] / RPM_REF) ** 2, axis=1),
    }  # fmt: skip
    first = t < HOVERING_SPLIT_S
    a = FlightLog("HOVERING_a", {k: v[first] for k, v in cols.items()}, source=str(path))
    b = FlightLog("HOVERING_b", {k: v[~first] for k, v in cols.items()}, source=str(path))
    return a, b


def run_hovering(path: Path, seed: int = 0) -> SetResult:
    """HOVERING: holds at 0.08-1.7 m with rpm as the thrust input (reported, not judged)."""
    a, b = load_hovering(path)
    s = RealSet("HOVERING", "reported: ground-effect thrust from the rpm (thrust ~ rpm^2)")
    report = diagnose([a], [b], VEHICLE, seed)
    gap, mean = _near_gap(report)
    return SetResult(s, report, gap, mean)


WITHHELD_LATENCY_S = 0.06


def with_latency(logs: Sequence[FlightLog], delay_s: float) -> list[FlightLog]:
    """The logs with the thrust command logged ``delay_s`` early: the vehicle acts on it
    ``delay_s`` later than the log says (a withheld latency on top of the real flight)."""
    out = []
    for g in logs:
        t = g["t"]
        out.append(g.with_columns(thrust_cmd=np.interp(t + delay_s, t, g["thrust_cmd"])))
    return out


def run_withheld_latency(root: Path, seed: int = 0) -> SetResult:
    """LOW with a withheld command latency (:data:`WITHHELD_LATENCY_S`) on every flight, the
    HIGH reference flights too: two effects at once on a real vehicle, one of them known."""
    s = RealSet(
        "LOW+latency",
        f"ground_effect_thrust and latency (+{1000 * WITHHELD_LATENCY_S:.0f} ms on top of the "
        "vehicle's own)",
    )
    d = WITHHELD_LATENCY_S
    train = with_latency(load_set(root, "LOW", (1, 2)), d)
    test = with_latency(load_set(root, "LOW", (3, 4, 5)), d)
    refs = {"HIGH": with_latency(load_set(root, "HIGH", (1, 2)), d)}
    report = diagnose(train, test, VEHICLE, seed, references=refs)
    gap, mean = _near_gap(report)
    return SetResult(s, report, gap, mean)


def judge_withheld(r: SetResult, plain: SetResult | None) -> tuple[bool, str]:
    """Both effects named; the fitted delay against the plain LOW one (its own latency)."""
    fams = {m.family for f in r.verdict.combination for m in f.members}
    delay = next(
        (v for f in r.verdict.combination for k, v in f.params.items() if k.endswith("delay_s")),
        None,
    )
    ok = {GE_FAMILY, "latency"} <= fams
    what = f"{r.verdict.effect} {r.verdict.status}, closure {r.verdict.closure_test:.2f}"
    what += f", fitted delay {_fmt(delay)} s"
    if plain is not None:
        own = plain.report.diagnosis.ranking
        base = next((x.fit.params.get("delay_s") for x in own if x.fit.family == "latency"), None)
        what += f" (LOW alone, latency candidate: {_fmt(base)} s)"
    return ok, what


def judge(results: Sequence[SetResult]) -> list[tuple[str, bool, str]]:
    """(set, truth met, what was measured) per set."""
    by = {r.set.name: r for r in results}
    out = []
    if "LOW" in by:
        r = by["LOW"]
        v = r.verdict
        hi = r.band[1] if r.band else None
        ok = (
            v.family == GE_FAMILY
            and hi is not None
            and hi <= NEAR_Z_OVER_R
            and v.closure_test >= 0.60
        )
        out.append(
            ("LOW", ok, f"{v.family} ({v.effect}), band {r.band}, closure {v.closure_test:.2f}")
        )
    if "HIGH" in by:
        v = by["HIGH"].verdict
        out.append(("HIGH", v.family != GE_FAMILY, f"{v.family} ({v.effect}) {v.status}"))
    if "CHEESEMAN" in by and "LOW" in by:
        c, low = by["CHEESEMAN"], by["LOW"]
        ok = c.near_gap_before < low.near_gap_before
        ratios = "; ".join(
            f"fitted T_IGE/T_OGE at z/R {zr:g}: {_fmt(ge_ratio(c.report, zr))} vs LOW "
            f"{_fmt(ge_ratio(low.report, zr))}"
            for zr in (0.5, 1.0, 2.0)
        )
        out.append(
            (
                "CHEESEMAN",
                ok,
                f"GE gap below z/R {NEAR_Z_OVER_R:g}: {c.near_gap_before:.3f} vs LOW "
                f"{low.near_gap_before:.3f} m/s^2 (mean residual {c.near_mean:+.3f} vs "
                f"{low.near_mean:+.3f}); verdict {c.verdict.family} ({c.verdict.effect}); "
                f"{ratios}",
            )
        )
    return out


def judge_thesis(results: Sequence[SetResult]) -> list[tuple[str, bool | None, str]]:
    """(set, truth met or None when only reported, what was measured) per thesis set."""
    by = {r.set.name: r for r in results}
    base = by.get("NO_COMPENSATION")
    out: list[tuple[str, bool | None, str]] = []
    for r in results:
        v = r.verdict
        what = (
            f"{v.family} ({v.effect}) {v.status}, closure {v.closure_test:.2f}, band {r.band}; "
            f"GE gap below z/R {NEAR_Z_OVER_R:g} {r.near_gap_before:.3f} m/s^2 (mean "
            f"{r.near_mean:+.3f}); fitted T_IGE/T_OGE at z/R 1.67: {_fmt(ge_ratio(r.report, 1.67))}"
        )
        ok: bool | None = None
        if r.set.name == "NO_COMPENSATION":
            ok = v.family == GE_FAMILY
        elif r.set.name == "HIGH_ALTITUDE":
            ok = v.family != GE_FAMILY
        elif base is not None:
            what += f" (NO_COMPENSATION {base.near_gap_before:.3f})"
        out.append((r.set.name, ok, what))
    return out
