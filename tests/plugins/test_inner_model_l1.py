"""``inner_model_l1``: an L1 cost on every change of the whole command (a play on it, the
held-back part carried in the injection's deficit), issue 23. Single steps of the law, then
in-process lock-step flights: deterministic, no real-time threshold."""

from __future__ import annotations

import numpy as np
import pytest

from gcs.scenarios import L1_BAND_M_S, L1_SMOOTH_S, bebop_hover
from lab.sim.rigid_twin import fly_twin
from plugins.base import NO_DETECTION, AltitudeMeasurements, Detection, Reference
from plugins.controllers import CONTROLLERS
from tests.support.command_scores import score_laws

DT = 0.05
REF = Reference(0.5)


def still(k: int, y_v_m: float = 0.5, y_i_m_s: float = 0.0) -> AltitudeMeasurements:
    """Step k of a vehicle that does not move (the command's effect is not fed back)."""
    return AltitudeMeasurements(t_s=k * DT, y_r_m=0.5, y_i_m_s=y_i_m_s, y_v_m=y_v_m, t_v_s=k * DT)


def fault(delta_m: float) -> Detection:
    return Detection(True, 1.0, (delta_m, 0.0), delta_m, 0.0)


def test_the_command_does_not_follow_small_reversals_and_still_injects_all_of_d() -> None:
    """D = a ramp to 0.2 m with a 2 mm wobble at every step (the SITL's 1-4 Hz motion), then
    held: the law without the cost reverses its command with the wobble, with it the command
    only rises and falls once; the total injected still reaches D, within the play's
    hysteresis band * lag."""

    def run(band: float) -> tuple[np.ndarray, float]:
        # anchor_s = DT: the estimate D takes the detector's delta at once
        law = CONTROLLERS.create(
            "inner_model_l1", anchor_s=DT, smooth_s=L1_SMOOTH_S, command_band_m_s=band
        )
        out = []
        for k in range(200):
            delta = 0.002 * min(k, 100) + (0.002 if k % 2 and k < 100 else 0.0)
            out.append(law.update(still(k), REF, fault(delta)))
        return np.array(out), float(np.sum(out) * DT)

    free, free_total = run(0.0)
    cost, cost_total = run(L1_BAND_M_S)
    assert np.any(np.diff(free[10:100]) < -1e-3)  # the law's own command reverses
    rises = np.flatnonzero(np.diff(cost) > 1e-9)
    falls = np.flatnonzero(np.diff(cost) < -1e-9)
    assert rises.size and falls.size and rises.max() < falls.min()  # one rise, then one fall
    assert np.sum(np.abs(np.diff(cost))) < 0.2 * np.sum(np.abs(np.diff(free)))
    assert free_total == pytest.approx(0.2, abs=1e-3)
    assert cost_total == pytest.approx(0.2, abs=L1_BAND_M_S * L1_SMOOTH_S + 1e-3)


def test_a_held_back_height_correction_is_delivered_not_a_dead_zone() -> None:
    """No fault; at the reference for 0.5 s, then 5 cm below it: the PD asks
    0.6 x 0.05 = 0.03 m/s, less than the 0.07 m/s band. The play holds the command at first,
    but what it holds back builds the deficit, and within 2.5 s the command is the PD's
    request (a play without the carried deficit would hold it at 0: a 12 cm dead zone)."""
    law = CONTROLLERS.create("inner_model_l1", kp1=0.6, kd1=0.2, anchor_s=DT, smooth_s=0.15,
                             command_band_m_s=0.07)  # fmt: skip
    out = [law.update(still(k, y_v_m=0.5 if k < 10 else 0.45), REF, fault(0.0)) for k in range(60)]
    assert out[9] == pytest.approx(0.0, abs=1e-12)
    assert out[10] == pytest.approx(0.0, abs=1e-12)  # held by the play
    assert out[-1] == pytest.approx(0.03, abs=1e-3)  # and then delivered


def test_without_a_trusted_model_the_command_is_the_plain_law() -> None:
    """Nothing injected (the model misses y_i by more than trust_rms_m_s): no deficit could
    carry a held-back request, so the law sends inner_model's command (its PD part), step
    for step, without the play."""
    params = {"kp1": 0.6, "kd1": 0.2, "trust_rms_m_s": 1e-6}
    law = CONTROLLERS.create("inner_model_l1", command_band_m_s=0.07, **params)
    plain = CONTROLLERS.create("inner_model", **params)
    for k in range(40):
        meas = still(k, y_v_m=0.5 - 0.001 * k, y_i_m_s=0.02)
        w = law.update(meas, REF, NO_DETECTION)  # no fault: the model bank learns
        assert w == pytest.approx(plain.update(meas, REF, NO_DETECTION), abs=1e-12)
        assert w == pytest.approx(0.6 * 0.001 * k - 0.2 * 0.02, abs=1e-12)


def test_a_negative_band_is_refused() -> None:
    with pytest.raises(ValueError, match="command_band_m_s"):
        CONTROLLERS.create("inner_model_l1", command_band_m_s=-0.01)


def test_l1_row_is_more_accurate_than_the_smooth_row_at_the_same_smoothness() -> None:
    """The 6-DOF twin of ``gcs fly`` (``lab.sim.rigid_twin``), bebop-hover, seeds 0-3
    (``benchmarks/bench_smoothness.py --vehicle rigid_body --seeds 4 --rows
    pd,ftc1,inner_model_smooth,inner_model_l1``): RMSE PD 0.0262, FTC 1 0.0200, smooth
    0.0157, l1 0.0138 m; v_z total variation 0.311 / 0.336 / 0.128 / 0.125 m/s per s."""
    spec = fly_twin(bebop_hover(), None, None)
    scores = score_laws(spec, ("pd", "ftc1", "inner_model_smooth", "inner_model_l1"), seeds=4)
    rmse, tv, clamp = scores.rmse, scores.tv, scores.clamp
    row = spec.controllers["inner_model_l1"].params
    assert (row["smooth_s"], row["command_band_m_s"]) == (L1_SMOOTH_S, L1_BAND_M_S)
    assert rmse["inner_model_l1"] < 0.6 * rmse["pd"], rmse  # 0.53
    assert rmse["inner_model_l1"] < 0.8 * rmse["ftc1"], rmse  # 0.69
    assert rmse["inner_model_l1"] < 0.93 * rmse["inner_model_smooth"], rmse  # 0.88
    assert tv["inner_model_l1"] < 1.05 * tv["inner_model_smooth"], tv  # 0.98
    assert tv["inner_model_l1"] < 0.5 * tv["pd"], tv  # 0.40
    assert clamp["inner_model_l1"] == 0.0, clamp


def test_the_command_keeps_the_band_off_its_limit() -> None:
    """A large fast rise of D asks for more than max_vz_m_s: the command rises to the limit
    less the band (the play acts on the limited command, so it stays off the guard's clamp)
    and comes back once D stops."""
    law = CONTROLLERS.create("inner_model_l1", anchor_s=DT, smooth_s=L1_SMOOTH_S,
                             command_band_m_s=L1_BAND_M_S, max_vz_m_s=0.5)  # fmt: skip
    out = [law.update(still(k), REF, fault(min(0.05 * k, 0.5))) for k in range(60)]
    assert max(out) == pytest.approx(0.5 - L1_BAND_M_S, abs=1e-12)
    assert abs(out[-1]) < 0.1


def test_a_play_on_c_alone_is_refused() -> None:
    with pytest.raises(ValueError, match="smooth_band_m_s"):
        CONTROLLERS.create("inner_model_l1", smooth_band_m_s=0.01)
