"""The independent generators apply their withheld effects (rotorpy: needs the bench extra),
and the ArduPilot session's scripted barometer glitch grows near the floor."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from lab.diagnose.generators.ardupilot_session import BaroScript


def _hover_thrust(withheld: object, height_m: float) -> float:
    from lab.diagnose.generators import rotorpy_cases as rc

    plan = rc.Plan((height_m,), 3.0, False)
    log = rc.fly(plan, withheld, np.random.default_rng(1), "hover")  # type: ignore[arg-type]
    return float(np.median(log["thrust_cmd"][log["t"] > 1.5]))


def test_rotorpy_ground_effect_lowers_the_hover_command_only_near_the_floor() -> None:
    pytest.importorskip("rotorpy")
    from lab.diagnose.generators.rotorpy_cases import Withheld

    ge = Withheld(ground_effect={"name": "cheeseman_bennett", "k": 1.5})
    low_clean, low_ge = _hover_thrust(Withheld(), 0.15), _hover_thrust(ge, 0.15)
    high_clean, high_ge = _hover_thrust(Withheld(), 1.2), _hover_thrust(ge, 1.2)
    assert low_ge < 0.97 * low_clean  # z/r ~1.9 (SE3 has no integrator): ~4 % more thrust
    assert high_ge == pytest.approx(high_clean, rel=0.005)  # z/r 12: none


def test_rotorpy_cases_are_seeded_and_name_their_truth() -> None:
    pytest.importorskip("rotorpy")
    from lab.diagnose.generators.rotorpy_cases import cases

    a, b = cases(9, seed=4), cases(9, seed=4)
    assert [c.withheld for c in a] == [c.withheld for c in b]
    pair = next(c for c in a if c.kind == "double:drag+thrust_scale_drift")
    assert pair.truth == ("drag", "thrust_scale_drift")
    assert pair.withheld.drag_c_dz is not None and pair.withheld.battery_sag_per_s > 0


def test_scripted_baro_glitch_is_larger_near_the_floor() -> None:
    bias = BaroScript({"mode": "ge_bias", "amplitude_m": 0.2, "decay_z_over_r": 1.0}, 0.175, 0)
    assert bias.value(0.0, 0.0) == pytest.approx(0.2)
    assert abs(bias.value(0.0, 2.0)) < 0.001
    episodes = BaroScript({"mode": "episodes", "rate_hz": 2.0, "magnitude_m": 0.3}, 0.175, 0)
    low = [episodes.value(0.2 * k, 0.2) != 0.0 for k in range(2000)]
    high = [episodes.value(400.0 + 0.2 * k, 2.5) != 0.0 for k in range(2000)]
    assert np.mean(low) > 5 * max(np.mean(high), 1e-3)


def test_unknown_generator_is_a_clear_error() -> None:
    from lab.cli import app

    result = CliRunner().invoke(app, ["gap-bench", "--generator", "nope", "--cases", "1"])
    assert result.exit_code == 2
    assert "rotorpy" in result.output
