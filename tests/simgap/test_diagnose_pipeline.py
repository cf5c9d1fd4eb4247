"""The diagnoser end to end on simulator logs: channels, where, which, how much, CLI."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader
from typer.testing import CliRunner

from lab.cli import app
from lab.diagnose.pseudo_real import (
    BEBOP,
    Hidden,
    fly,
    height_grid,
    holds_plan,
    landing_plan,
    nominal_vehicle,
)
from simgap.logs import NEGATED_WHEN_Z_DOWN, FlightLog, load_logs, write_log
from simgap.pipeline import GapReport, diagnose, to_json
from simgap.signals import is_held

HOLD_S = 5.0


def _flights(hidden: Hidden, seed: int):  # type: ignore[no-untyped-def]
    """Train at some heights, test at others (split by flight and by condition)."""
    rng = np.random.default_rng(seed)
    tr = [(12.0, 6.0, 3.0, 2.0), (2.5, 8.0, 3.5)]
    te = [(9.0, 4.0, 2.2), (2.8, 7.0, 3.2)]
    train = [
        fly(holds_plan(height_grid(BEBOP, tr[0]), HOLD_S, 1.0), BEBOP, hidden, rng, name="train0"),
        fly(
            landing_plan(height_grid(BEBOP, tr[1]), HOLD_S, 1.0), BEBOP, hidden, rng, name="train1"
        ),
    ]
    test = [
        fly(holds_plan(height_grid(BEBOP, te[0]), HOLD_S, 1.0), BEBOP, hidden, rng, name="test0"),
        fly(landing_plan(height_grid(BEBOP, te[1]), HOLD_S, 1.0), BEBOP, hidden, rng, name="test1"),
    ]
    return train, test


@pytest.fixture(scope="module")
def ge_logs():  # type: ignore[no-untyped-def]
    return _flights(Hidden(ground_effect=("thesis", {"radius_scale": 4.0})), seed=3)


@pytest.fixture(scope="module")
def ge_report(ge_logs) -> GapReport:  # type: ignore[no-untyped-def]
    train, test = ge_logs
    return diagnose(train, test, nominal_vehicle(BEBOP), seed=0)


def test_dynamics_residual_is_ground_effect_shaped(ge_report: GapReport) -> None:
    chs = ge_report.channels_test["dynamics"]
    r = np.concatenate([c.residual for c in chs])
    z_over_r = np.concatenate([c.height_m for c in chs]) / BEBOP.rotor_radius_m
    near, far = r[z_over_r < 3.0], r[z_over_r > 8.0]
    # eq. (5.36) with R = 4 r: +12 % thrust at z = 3 r, i.e. > 1 m/s^2 more than nominal
    assert np.mean(near) > 1.0
    assert abs(np.mean(far)) < 0.1
    alt = np.concatenate([c.residual for c in ge_report.channels_test["altimeter"]])
    assert np.sqrt(np.mean(alt**2)) < 0.01  # no altimeter fault: nothing blamed there


def test_where_locates_the_gap_near_the_ground(ge_report: GapReport) -> None:
    main = ge_report.main_where
    assert main is not None and main.channel == "dynamics" and main.significant
    assert main.band is not None and main.band[0] <= 2.0 and main.band[1] <= 8.0
    assert not ge_report.where["altimeter"].significant


def test_ground_effect_is_ranked_first_and_closes_the_gap(ge_report: GapReport) -> None:
    v = ge_report.diagnosis.verdict
    assert v.family == "ground_effect_thrust" and v.status == "explained"
    assert v.closure_test >= 0.8
    thesis = next(r for r in ge_report.diagnosis.ranking if r.fit.effect == "thesis")
    scale = thesis.fit.params["radius_scale"]
    lo, hi = thesis.fit.ci95["radius_scale"]
    assert abs(scale - 4.0) < 0.3 and lo < scale < hi
    weights = [r.weight for r in ge_report.diagnosis.ranking]
    assert abs(sum(weights) - 1.0) < 1e-9


def test_json_has_the_documented_shape(ge_report: GapReport) -> None:
    j = json.loads(json.dumps(to_json(ge_report)))
    assert set(j["where"]) >= {"channel", "z_over_R_band", "windows"}
    assert len(j["where"]["z_over_R_band"]) == 2
    assert all(len(w) == 2 for w in j["where"]["windows"])
    for r in j["ranking"]:
        assert set(r) >= {"effect", "family", "channel", "params", "weight", "closure_test"}
    assert set(j["verdict"]) >= {"family", "effect", "explained", "closure_test"}
    assert j["verdict"]["explained"] is True
    assert j["thrust_map"]["estimated"] is True
    # the thrust map estimated far from the ground: T/W = 2.5 of the simulated vehicle
    assert abs(j["thrust_map"]["hover_thrust_cmd"] - 0.4) < 0.02


def test_clean_flights_are_not_blamed() -> None:
    train, test = _flights(Hidden(), seed=5)
    v = diagnose(train, test, nominal_vehicle(BEBOP), seed=0).diagnosis.verdict
    assert v.family == "none" and v.status == "no_gap"


def test_cli_diagnose_writes_report_and_json(ge_logs, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    train, test = ge_logs
    paths = []
    for g in (*train, *test):
        paths.append(tmp_path / f"{g.name}.csv")
        write_log(g, paths[-1])
    out = tmp_path / "report"
    args = ["diagnose", "--train", str(paths[0]), "--train", str(paths[1])]
    args += ["--test", str(paths[2]), "--test", str(paths[3])]
    args += ["--vehicle", "mass_kg=0.5,rotor_radius_m=0.0762,motor_time_constant_s=0.02"]
    args += ["--out", str(out), "--json", str(tmp_path / "d.json")]
    args += ["--rrd", str(tmp_path / "d.rrd")]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "ground_effect_thrust" in result.output
    j = json.loads((tmp_path / "d.json").read_text())
    assert j["verdict"]["family"] == "ground_effect_thrust"
    for name in ("report.md", "heatmap.png", "overlay.png", "ranking.png", "report.json"):
        assert (out / name).stat().st_size > 0
    assert "## Where" in (out / "report.md").read_text()
    # the rerun recording reopens with the residuals of the test logs, before and after
    summary = RrdReader(tmp_path / "d.rrd").stream().collect().summary()
    assert f"/{paths[2].stem}/dynamics/residual" in summary
    assert f"/{paths[2].stem}/dynamics/after" in summary
    assert f"/{paths[3].stem}/height_over_R" in summary


def test_cli_says_which_analysis_needs_which_column(tmp_path: Path) -> None:
    rows = "".join(f"{0.01 * k:.2f},1.0\n" for k in range(300))
    for name in ("a", "b"):
        (tmp_path / f"{name}.csv").write_text("t,alt\n" + rows, encoding="utf-8")
    result = CliRunner().invoke(app, ["diagnose", str(tmp_path / "a.csv"), str(tmp_path / "b.csv")])
    assert result.exit_code == 2
    assert "altimeter channel needs alt and truth_z or z_vision" in result.output


def test_closed_loop_replay_is_reset_from_the_log(ge_report: GapReport) -> None:
    from simgap.closed_loop import HORIZON_S

    for ch in ge_report.channels_test["closed_loop"]:
        k = round(HORIZON_S / ch.dt_s)
        assert np.allclose(ch.residual[::k], 0.0)  # every horizon starts on the logged state
        assert np.sqrt(np.mean(ch.residual**2)) > 0.0  # and then runs on its own


def test_effect_band_is_near_the_ground_and_nothing_worse_outside(ge_report: GapReport) -> None:
    (band,) = [b for b in ge_report.effect_bands if b.channel == "dynamics"]
    assert band.band is not None and band.band[0] < 3.0 and band.band[1] <= 12.0
    assert band.worse_outside == ()


def test_export_fragment_loads_as_a_config(ge_report: GapReport, tmp_path: Path) -> None:
    from core.settings import load_settings
    from simgap.export import write_fragment

    frag, _ = write_fragment(ge_report.diagnosis.verdict, tmp_path / "found.yaml")
    settings = load_settings(tmp_path / "found.yaml")
    fit = ge_report.diagnosis.verdict.combination[0]
    assert settings.ground_effect.name == fit.members[0].effect == frag["ground_effect"]["name"]
    assert settings.ground_effect.params["radius_scale"] == pytest.approx(
        fit.params["radius_scale"], rel=1e-4
    )


@pytest.mark.e2e
@pytest.mark.slow
def test_simulator_rerun_with_the_found_effect_closes_the_trajectory_gap(
    ge_logs, ge_report: GapReport
) -> None:  # type: ignore[no-untyped-def]
    from lab.diagnose.rerun import rerun
    from simgap.export import fragment

    _, test = ge_logs
    frag, _ = fragment(ge_report.diagnosis.verdict)
    result = rerun(test, ge_report.vehicle, frag, seed=0)
    assert result.flights == 2 and result.bands
    assert result.rmse_after_m < 0.6 * result.rmse_before_m
    low = [b for b in result.bands if b.hi <= 4.0]
    assert low and all(b.rmse_after_m < b.rmse_before_m for b in low)


def _resampled(log: FlightLog, rate_hz: float) -> FlightLog:
    """The log as a logger at ``rate_hz`` would have written it: continuous columns sampled
    (linear), sample-and-hold sensor columns held (the newest value at or before each row)."""
    t = log["t"]
    grid = np.arange(t[0], t[-1], 1.0 / rate_hz)
    cols = {"t": grid}
    for c, v in log.columns.items():
        if c == "t":
            continue
        if is_held(v):
            cols[c] = v[np.searchsorted(t, grid, side="right") - 1]
        else:
            cols[c] = np.interp(grid, t, v)
    return replace(log, columns=cols)


def _as_ned(log: FlightLog) -> FlightLog:
    """The log in NED/FRD: z, vertical speeds and specific force, y and pitch negated."""
    return log.with_columns(**{c: -log[c] for c in NEGATED_WHEN_Z_DOWN if log.has(c)})


def _reloaded(logs, rate_hz: float, folder: Path) -> list[FlightLog]:  # type: ignore[no-untyped-def]
    """The logs resampled to ``rate_hz``, flipped to NED, written as CSV and loaded again."""
    folder.mkdir()
    paths = []
    for g in logs:
        paths.append(folder / f"{g.name}.csv")
        write_log(_as_ned(_resampled(g, rate_hz)), paths[-1])
    out = load_logs(paths)
    assert all(g.frame.startswith("NED (z down), detected from az") for g in out)
    assert all(np.median(g["truth_z"]) > 0.0 for g in out)
    return out


def _same_verdict(report: GapReport, reference: GapReport) -> None:
    v, v0 = report.diagnosis.verdict, reference.diagnosis.verdict
    # the family (thesis and cheeseman_bennett are one model: either may come first)
    assert (v.family, v.channel, v.status) == (v0.family, v0.channel, v0.status)
    assert abs(v.closure_test - v0.closure_test) < 0.05
    assert report.main_where is not None and reference.main_where is not None
    # the band's upper end is where the effect stops; its lower end can move by the floor bin
    # (z/R 0-1 mixes the parked vehicle, no rotor wash and so no GE altimeter fault, with the
    # take-off: 50 Hz gave (0, 12) against (2, 12) at 200 Hz on the same flights)
    band, band0 = report.main_where.band, reference.main_where.band
    assert band is not None and band0 is not None and band[1] == band0[1], (band, band0)
    assert abs(band[0] - band0[0]) <= 2.0, (band, band0)
    assert any("detected from az" in n for n in report.notes)


@pytest.mark.parametrize("rate_hz", [100.0, 500.0])
def test_ned_logs_at_other_rates_get_the_same_verdict(
    ge_logs, ge_report: GapReport, rate_hz: float, tmp_path: Path
) -> None:  # type: ignore[no-untyped-def]
    """Resampled (continuous columns sampled, held sensor columns held), flipped to NED and
    written as CSV: the loader detects the frame from gravity in az, and the diagnosis of the
    ground effect comes out as on the 200 Hz z-up logs."""
    logs = _reloaded([*ge_logs[0], *ge_logs[1]], rate_hz, tmp_path / "logs")
    _same_verdict(diagnose(logs[:2], logs[2:], nominal_vehicle(BEBOP), seed=0), ge_report)


def test_a_50_hz_log_keeps_the_altimeter_verdict_and_blames_no_lag(ge_logs, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """At 50 Hz the simulator's thrust command (new every 10 ms) is sampled slower than it
    changes: the fast dynamics candidates are left out and say why, instead of a lag that
    only smooths the folded-in content; the altimeter channel, resolved, keeps its verdict."""
    hidden = Hidden(fault=("ge_bias", {"amplitude_m": 0.1, "decay_z_over_r": 1.5}))
    train, test = _flights(hidden, seed=7)
    reference = diagnose(train, test, nominal_vehicle(BEBOP), seed=0)
    assert reference.diagnosis.verdict.family == "altimeter_ground_effect"
    logs = _reloaded([*train, *test], 50.0, tmp_path / "logs")
    report = diagnose(logs[:2], logs[2:], nominal_vehicle(BEBOP), seed=0)
    _same_verdict(report, reference)
    skipped = report.library.skipped
    assert "not band-limited" in skipped["effect:actuator_lag@dynamics"]
    assert "effect:latency@dynamics" in skipped
    # the same ground-effect logs at 50 Hz: no fast effect is blamed for the dynamics gap
    ge = _reloaded([*ge_logs[0], *ge_logs[1]], 50.0, tmp_path / "ge")
    v = diagnose(ge[:2], ge[2:], nominal_vehicle(BEBOP), seed=0).diagnosis.verdict
    assert v.family not in ("actuator_lag", "latency")


def test_logs_without_thrust_say_which_channels_could_not_be_built(ge_logs) -> None:  # type: ignore[no-untyped-def]
    train, test = ([replace(g, columns={c: v for c, v in g.columns.items() if c != "thrust_cmd"})
                    for g in logs] for logs in ge_logs)  # fmt: skip
    report = diagnose(train, test, nominal_vehicle(BEBOP), seed=0)
    assert "dynamics" not in report.where
    assert "channel dynamics not built: no column thrust_cmd" in report.notes


def test_flights_that_never_rest_take_the_resting_height_of_those_that_do(ge_logs) -> None:  # type: ignore[no-untyped-def]
    """The hold flights never sit on the floor; a touchdown in them (a fault pushing the
    vehicle down) is contact all the same: they get the landing flights' resting height."""
    from simgap.channels import flight_signals, pooled_rest_height

    logs = [*ge_logs[0], *ge_logs[1]]
    vehicle = nominal_vehicle(BEBOP)
    own = [flight_signals(g, vehicle) for g in logs]
    rests = {g.name: s.rest_height_m for g, s in zip(logs, own, strict=True)}
    assert rests["train0"] is None and rests["test0"] is None  # holds only
    assert rests["train1"] is not None and rests["test1"] is not None  # they land and sit
    pooled = pooled_rest_height(logs, own, vehicle)
    expected = float(np.median([rests["train1"], rests["test1"]]))
    assert pooled[0].rest_height_m == pytest.approx(expected)
    assert pooled[1] is own[1]  # a flight that rests keeps its own
