"""The multi-controller (Table 5.3) and bebop-hover (Table 5.5) scenarios, specs from config."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from core.settings import ConfigError, default_config_text, load_settings
from gcs.scenarios import (
    SCENARIOS,
    Scenario,
    bebop_hover,
    from_settings,
    hover_ge,
    multi_controller,
    with_settings,
)
from lab.cli import app
from lab.sim.runner import LOG_COLUMNS, run_scenario
from lab.sim.vision import VisionAltitude


@pytest.fixture(scope="module")
def multi_runs():
    spec = multi_controller()
    return {c: [run_scenario(spec, c, seed=s) for s in range(5)] for c in ("classical", "multi")}


@pytest.fixture(scope="module")
def bebop_runs():
    spec = bebop_hover()
    return {c: [run_scenario(spec, c, seed=s) for s in range(5)] for c in ("pd", "ftc1", "ftc2")}


def test_builtin_scenarios_are_registered_by_name():
    assert set(SCENARIOS) == {"hover-ge", "multi-controller", "bebop-hover"}
    assert "multi" not in hover_ge().controllers  # Table 5.4 has PD / FTC 1 / FTC 2 only
    m = multi_controller()
    assert {k: (r.plugin, r.params["kp1"], r.params["kd1"]) for k, r in m.controllers.items()} == {
        "classical": ("pd", 0.5, 0.02),
        "multi": ("multi", 0.5, 0.02),
    }


def test_multi_controller_takes_off_then_descends_to_0_4_m_at_30_hz(multi_runs):
    s = multi_runs["classical"][0].series
    t, z = s["t"], s["truth_z"]
    assert z[0] == 0.0 and s["vz_cmd"][0] == 0.5  # on the floor, autopilot take-off climb
    before = t < 5.0
    assert abs(z[before][-1] - 1.0) < 0.05  # the take-off ends near 1 m
    assert set(np.round(np.diff(t), 6)) == {0.03, 0.04}  # 30 Hz on the 100 Hz inner grid
    assert np.all(np.abs(z[t > 30.0] - 0.4) < 0.15) and abs(np.median(z[t > 15.0]) - 0.4) < 0.02


def test_multi_controller_beats_the_classical_pd_on_mean_statistics(multi_runs):
    mean = {
        c: {a: np.mean([getattr(r.metrics, a) for r in runs]) for a in ("rmse_m", "std_error_m")}
        for c, runs in multi_runs.items()
    }
    assert mean["multi"]["rmse_m"] < mean["classical"]["rmse_m"]
    assert mean["multi"]["std_error_m"] < mean["classical"]["std_error_m"]
    for r in multi_runs["multi"]:
        m = r.metrics
        assert m.rmse_m**2 == pytest.approx(m.mean_error_m**2 + m.std_error_m**2)


def test_bebop_hover_vision_is_variable_and_late_and_the_outer_loop_waits_for_it(bebop_runs):
    s = bebop_runs["pd"][0].series
    new_frame = np.diff(s["z_vision"]) != 0.0
    assert not np.all(new_frame) and np.any(new_frame)  # 20 Hz checks, ~15 Hz frames
    held = ~new_frame & (s["t"][1:] > 0.5)
    assert np.all(np.diff(s["vz_cmd"])[held] == 0.0)  # no new frame: command held
    assert np.mean(new_frame) == pytest.approx(0.05 * 15.0, abs=0.08)
    # vision lags the truth by ~50 ms + the frame age: it matches an older truth better
    z, zv = s["truth_z"], s["z_vision"]
    assert np.mean(np.abs(zv[2:] - z[:-2])) < np.mean(np.abs(zv[2:] - z[2:]))


def test_bebop_hover_ftc_laws_beat_pd_on_the_mean(bebop_runs):
    mean = {c: np.mean([r.metrics.rmse_m for r in runs]) for c, runs in bebop_runs.items()}
    assert mean["ftc1"] < mean["pd"] and mean["ftc2"] < mean["pd"]


def test_same_seed_same_arrays_in_the_new_scenarios():
    for spec, row in ((multi_controller(), "multi"), (bebop_hover(), "ftc1")):
        spec = dataclasses.replace(spec, duration_s=20.0)
        a, b = run_scenario(spec, row, seed=7), run_scenario(spec, row, seed=7)
        for col in LOG_COLUMNS:
            assert np.array_equal(a.series[col], b.series[col]), (spec.name, col)


def test_jittered_vision_is_seeded_and_bounded():
    def sample_times(seed: int) -> np.ndarray:
        vision = VisionAltitude(1.0 / 15.0, 0.0, 0.0, np.random.default_rng(seed), jitter_s=0.02)
        times = []
        for k in range(1000):
            vision.observe(k * 0.01, 1.0)
            times.append(vision.latest(k * 0.01)[0])
        return np.unique(times)

    a, b, c = sample_times(1), sample_times(1), sample_times(2)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    dt = np.diff(a)
    # scheduled every 1/15 s +- 20 ms, taken at the next 10 ms inner step
    assert dt.min() >= 1.0 / 15.0 - 0.03 - 1e-9 and dt.max() <= 1.0 / 15.0 + 0.03 + 1e-9
    assert dt.std() > 0.005 and abs(dt.mean() - 1.0 / 15.0) < 0.002
    with pytest.raises(ValueError, match="jitter"):
        VisionAltitude(0.05, 0.0, 0.0, np.random.default_rng(0), jitter_s=0.05)


def test_default_config_builds_the_table_5_5_spec():
    spec, ref = from_settings(load_settings()), bebop_hover()
    for f in (
        "name", "reference_m", "start_altitude_m", "vision_delay_s", "vision_jitter_s",
        "vision_noise_m", "airframe", "altimeter_period_s", "fault", "kp2",
        "detector", "outer_period_s",
    ):  # fmt: skip
        assert getattr(spec, f) == getattr(ref, f), f
    assert spec.vision_period_s == pytest.approx(ref.vision_period_s, abs=1e-4)
    assert dict(spec.detector_params) == {"w": (1.0, 0.5), "j_th": 0.2}
    assert {k: dict(r.params) for k, r in spec.controllers.items()} == {
        k: dict(r.params) for k, r in ref.controllers.items()
    }
    assert spec == ref  # the embedded config is the table's set-up, exactly


def test_the_default_config_leaves_the_other_scenarios_their_own_values():
    s = load_settings()  # scenario.name: bebop-hover
    assert from_settings(s, "multi-controller") == multi_controller()
    assert with_settings(hover_ge("stochastic_ge"), s) == hover_ge("stochastic_ge")
    changed = load_settings(overrides={"controller.params": {"ka_pos": 0.4}})
    hover = with_settings(hover_ge(), changed)
    assert hover.controllers["ftc1"].params["ka_pos"] == 0.4  # the section of the same plugin
    assert hover.reference_m == hover_ge().reference_m  # the scenario section is bebop-hover's


def test_config_values_reach_the_spec_and_controller_params_merge():
    s = load_settings(
        overrides={
            "controller.params": {"ka_pos": 0.4},
            "detector.params": {"j_th": 0.3},
            "scenario.reference_m": 0.3,
            "safety.max_vz_m_s": 0.4,
        }
    )
    spec = from_settings(s)
    assert spec.reference_m == 0.3 and spec.detector_params["j_th"] == 0.3
    assert spec.detector_params["w"] == (1.0, 0.5)  # merged with the scenario's
    assert spec.controllers["ftc1"].params["ka_pos"] == 0.4
    assert spec.controllers["ftc1_rate"].params["ka_pos"] == 0.4
    assert spec.controllers["ftc1"].params["ka_neg"] == 0.2
    assert "ka_pos" not in spec.controllers["pd"].params
    assert all(r.params["max_vz_m_s"] == 0.4 for r in spec.controllers.values())
    assert from_settings(s, "multi-controller").controllers["multi"].plugin == "multi"
    with pytest.raises(ConfigError, match=r"scenario\.name"):
        load_settings(overrides={"scenario.name": "nope"})
    with pytest.raises(ValueError, match="unknown scenario"):
        from_settings(s, "nope")


def test_scenario_rejects_inconsistent_values():
    with pytest.raises(ValueError, match="baseline"):
        Scenario(name="x", baseline="nope")
    with pytest.raises(ValueError, match="statistic"):
        Scenario(name="x", stats=("rmse", "median"))
    with pytest.raises(ValueError, match="outer_period_s"):
        Scenario(name="x", outer_period_s=0.005)


def test_gcs_sim_multi_controller_prints_table_5_3_and_writes_json(tmp_path):
    out = tmp_path / "t53.json"
    result = CliRunner().invoke(
        app, ["sim", "multi-controller", "--seeds", "1", "--json", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert "0.1082" in result.output and "0.2248" in result.output
    record = json.loads(out.read_text())
    assert set(record["controllers"]) == {"classical", "multi"}
    entry = record["controllers"]["multi"]
    assert set(entry["reduction_pct"]) == {"max_abs_error", "mean_error", "std_error", "rmse"}
    assert record["thesis"]["improvement_pct"]["multi"] == pytest.approx(39.1, abs=0.1)


def test_gcs_sim_bebop_hover_runs_from_a_config_file(tmp_path):
    data = yaml.safe_load(default_config_text())
    data["scenario"]["duration_s"] = 12.0
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(yaml.safe_dump(data), encoding="utf-8")
    out = tmp_path / "t55.json"
    result = CliRunner().invoke(
        app,
        ["sim", "bebop-hover", "--seeds", "1", "--config", str(cfg), "--json", str(out),
         "--controllers", "pd,ftc1"],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "0.0514" in result.output and "0.0277" in result.output
    record = json.loads(out.read_text())
    assert set(record["controllers"]) == {"pd", "ftc1"}
    assert record["thesis"]["improvement_pct"]["ftc1"] == pytest.approx(85.55, abs=0.05)
    bad = CliRunner().invoke(app, ["sim", "bebop-hover", "--config", str(tmp_path / "none.yaml")])
    assert bad.exit_code == 2 and "no such configuration file" in bad.output
