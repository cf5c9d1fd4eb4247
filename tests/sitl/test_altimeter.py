"""Altimeter sensor model and the thesis's scheduled fault plugin."""

from __future__ import annotations

import numpy as np
import pytest

from core.vehicle_settings import AltimeterSettings
from plugins.base import AltimeterContext
from plugins.faults import ALTIMETER_FAULTS
from plugins.faults.scheduled import ScheduledFault
from sitl.altimeter import Altimeter


def ctx(t: float) -> AltimeterContext:
    return AltimeterContext(t, 0.5, 0.5, 0.0, 0.0, 0.0762)


def fly(alt: Altimeter, duration_s: float = 30.0, dt: float = 0.01) -> list[float]:
    return [alt.sample(k * dt, 0.5) for k in range(round(duration_s / dt))]


def test_scheduled_fault_follows_the_thesis_windows_and_range():
    fault = ALTIMETER_FAULTS.create("scheduled")
    fault.reset(np.random.default_rng(0))
    t = np.arange(0.0, 30.0, 0.01)
    d = np.array([fault.delta(ctx(x)) for x in t])
    inside = ((t >= 5) & (t < 6)) | ((t >= 15) & (t < 17)) | ((t >= 25) & (t < 28))
    assert np.all(d[~inside] == 0.0)
    assert np.all((d[inside] >= 0.01) & (d[inside] <= 0.2))
    # one value per 0.1 s slot (Simulink Uniform Random Number default sample time)
    assert len(np.unique(d[(t >= 15) & (t < 17)])) == 20
    assert np.all(np.diff(d[(t >= 5.0) & (t < 5.1)]) == 0.0)


def test_scheduled_fault_does_not_depend_on_the_call_rate():
    a, b = ScheduledFault(), ScheduledFault()
    a.reset(np.random.default_rng(4))
    b.reset(np.random.default_rng(4))
    fine = {round(x, 3): a.delta(ctx(x)) for x in np.arange(0.0, 30.0, 0.001)}
    for x in np.arange(0.0, 30.0, 0.05):
        assert b.delta(ctx(x)) == fine[round(x, 3)]


def test_scheduled_fault_parameters_and_errors():
    f = ScheduledFault(windows_s=[(1.0, 2.0)], low_m=-0.1, high_m=-0.05, sample_period_s=1.0)
    f.reset(np.random.default_rng(1))
    assert -0.1 <= f.delta(ctx(1.5)) <= -0.05 and f.delta(ctx(1.5)) == f.delta(ctx(1.99))
    with pytest.raises(ValueError, match="high_m"):
        ScheduledFault(low_m=0.2, high_m=0.1)
    with pytest.raises(RuntimeError, match="reset"):
        ScheduledFault().delta(ctx(5.5))


def test_altimeter_publishes_every_period_and_records_truth_of_every_sample():
    alt = Altimeter(AltimeterSettings(period_s=0.2, noise_m=0.0), ScheduledFault(), 0.0762,
                    np.random.default_rng(2))  # fmt: skip
    readings = np.array(fly(alt))
    truth = alt.truth.arrays()
    assert len(truth["t_s"]) == 3000 and truth["published"].sum() == 150
    assert np.allclose(np.diff(truth["t_s"][truth["published"]]), 0.2)
    assert np.array_equal(readings, 0.5 + truth["delta_m"])  # y_r = z + delta, no noise
    assert alt.published == (pytest.approx(29.8), readings[2980])


def test_altimeter_noise_is_seeded():
    def make(seed: int) -> Altimeter:
        fault = ALTIMETER_FAULTS.create("scheduled")
        return Altimeter(
            AltimeterSettings(noise_m=0.01), fault, 0.0762, np.random.default_rng(seed)
        )

    a, b, c = fly(make(3)), fly(make(3)), fly(make(4))
    assert a == b and a != c
    noise = np.array(a[:400]) - 0.5  # before the first fault window
    assert noise.std() == pytest.approx(0.01, rel=0.15)
