"""``inner_model`` with ``smooth_s``: the injection follows the fault's estimated displacement
through a first-order lag, so the command is about as smooth as PD's and still far more
accurate (issue 23). In-process lock-step runs: deterministic, no real-time threshold."""

from __future__ import annotations

import numpy as np
import pytest

from gcs.scenarios import SMOOTH_BAND_M_S, SMOOTH_S, bebop_hover
from plugins.base import AltitudeMeasurements, Detection, Reference
from plugins.controllers import CONTROLLERS
from tests.support.command_scores import score_laws


def test_a_lag_spreads_the_deficit_instead_of_dropping_it() -> None:
    """A jump of the detector's estimate: without the lag the whole displacement goes out in
    one step; with it c decays as exp(-t / tau) and the injected total still reaches it."""
    ref, dt = Reference(0.5), 0.05

    def run(smooth_s: float) -> list[float]:
        # anchor_s = dt: the estimate D takes the detector's delta at once
        law = CONTROLLERS.create("inner_model", anchor_s=dt, smooth_s=smooth_s)
        out = []  # at the reference and still: the PD adds nothing, the command is c
        for k in range(80):
            meas = AltitudeMeasurements(t_s=k * dt, y_r_m=0.5, y_i_m_s=0.0, y_v_m=0.5, t_v_s=k * dt)
            delta = 0.1 if k >= 10 else 0.0
            out.append(law.update(meas, ref, Detection(True, 1.0, (delta, 0.0), delta, 0.0)))
        return out

    sharp, smooth = np.array(run(0.0)), np.array(run(0.5))
    assert np.sum(sharp) * dt == pytest.approx(np.sum(smooth) * dt, abs=0.01)
    assert smooth.max() < 0.3 * sharp.max()
    assert np.sum(np.abs(np.diff(smooth))) < 0.3 * np.sum(np.abs(np.diff(sharp)))


def test_smooth_row_keeps_most_of_the_accuracy_with_a_pd_like_command() -> None:
    """Reduced z model, bebop-hover, seeds 0-3 (``benchmarks/bench_smoothness.py --seeds 4``:
    RMSE PD 0.0288, FTC 1 0.0244, inner_model 0.0159, smooth (0.35 s, play 0.01 m/s) 0.0195
    m; v_z total variation 0.304 / 0.342 / 0.701 / 0.162 m/s per s). The lag and the play
    are chosen on the SITL, where inner_model leads PD by more (docs/control-smoothness.md)."""
    spec = bebop_hover()
    scores = score_laws(spec, ("pd", "ftc1", "inner_model", "inner_model_smooth"), seeds=4)
    rmse, tv, clamp = scores.rmse, scores.tv, scores.clamp
    assert spec.controllers["inner_model_smooth"].params["smooth_s"] == SMOOTH_S
    assert spec.controllers["inner_model_smooth"].params["smooth_band_m_s"] == SMOOTH_BAND_M_S
    assert rmse["inner_model_smooth"] < 0.75 * rmse["pd"], rmse  # 0.67
    assert rmse["inner_model_smooth"] < 0.85 * rmse["ftc1"], rmse  # 0.80
    assert tv["inner_model_smooth"] < 0.7 * tv["pd"], tv  # 0.53
    assert tv["inner_model_smooth"] < 0.3 * tv["inner_model"], tv  # 0.23
    assert clamp["inner_model_smooth"] == 0.0, clamp


def test_a_play_on_the_injection_drops_small_reversals_and_keeps_the_deficit() -> None:
    """D = a slow ramp plus a 2 mm wobble at every step (the SITL's 1-4 Hz motion): with the
    play of 0.01 m/s the command stops reversing with the wobble, and once D stops the
    injected total still reaches it (what the play held back was carried, not lost)."""
    ref, dt = Reference(0.5), 0.05

    def run(band: float) -> tuple[np.ndarray, float]:
        law = CONTROLLERS.create("inner_model", anchor_s=dt, smooth_s=0.35, smooth_band_m_s=band)
        out = []
        for k in range(200):
            meas = AltitudeMeasurements(t_s=k * dt, y_r_m=0.5, y_i_m_s=0.0, y_v_m=0.5, t_v_s=k * dt)
            delta = 0.002 * min(k, 100) + (0.002 if k % 2 and k < 100 else 0.0)
            out.append(law.update(meas, ref, Detection(True, 1.0, (delta, 0.0), delta, 0.0)))
        return np.array(out), law._injected_m

    free, free_total = run(0.0)
    play, play_total = run(0.01)
    assert np.sum(np.abs(np.diff(play))) < 0.5 * np.sum(np.abs(np.diff(free)))
    assert np.any(np.diff(free[10:100]) < -1e-3)  # the free command reverses each step ...
    assert np.all(np.diff(play[10:100]) > -1e-9)  # ... the played one only rises with D
    assert free_total == pytest.approx(0.2, abs=1e-3)
    assert play_total == pytest.approx(0.2, abs=0.01 * 0.35 + 1e-3)  # within band * tau
