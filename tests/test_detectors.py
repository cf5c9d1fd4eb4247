"""Altimeter fault detectors: weighted residual (5.18-5.20) and the Kalman-filter variant."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from plugins.base import AltitudeMeasurements, Detector
from plugins.detectors import DETECTORS
from plugins.detectors.kalman import KalmanDetector
from plugins.detectors.residual import ResidualDetector


def stream(
    delta: Callable[[float], float],
    rng: np.random.Generator,
    duration_s: float = 20.0,
    jitter: bool = False,
    sigma_v: float = 0.005,
    sigma_r: float = 0.002,
    sigma_i: float = 0.02,
) -> list[tuple[AltitudeMeasurements, float]]:
    """Hover at 0.5 m with a slow 2 cm oscillation; y_r published every 0.2 s, vision every
    outer step (0.05 s, or 0.03-0.09 s with ``jitter``). Returns (measurement, true delta)."""
    out, t, t_pub, y_r = [], 0.0, -math.inf, 0.0
    while t < duration_s:
        z = 0.5 + 0.02 * math.sin(0.5 * t)
        vz = 0.01 * math.cos(0.5 * t)
        if t >= t_pub + 0.2 - 1e-9:
            t_pub, y_r = t, z + delta(t) + rng.normal(0.0, sigma_r)
        m = AltitudeMeasurements(
            t_s=t, y_r_m=y_r, y_i_m_s=vz + rng.normal(0.0, sigma_i),
            y_v_m=z + rng.normal(0.0, sigma_v), t_r_s=t_pub, t_v_s=t,
        )  # fmt: skip
        out.append((m, delta(t)))
        t += rng.uniform(0.03, 0.09) if jitter else 0.05
    return out


def run(det: Detector, data: list[tuple[AltitudeMeasurements, float]]) -> tuple[np.ndarray, ...]:
    det.reset()
    results = [det.update(m) for m, _ in data]
    t = np.array([m.t_s for m, _ in data])
    flags = np.array([d.fault for d in results])
    rates = np.array([d.delta_rate_m_s for d in results])
    return t, flags, rates


def step(t: float) -> float:
    return 0.2 if 10.0 <= t < 14.0 else 0.0


def ramp(t: float) -> float:
    return min(max(0.15 * (t - 10.0), 0.0), 0.3) if t < 16.0 else 0.0


DETECTOR_FACTORIES = {"residual": ResidualDetector, "kalman": KalmanDetector}


def test_registry_has_both_detectors():
    assert {"residual", "kalman"} <= set(DETECTORS.names())
    for name in DETECTORS.names():
        assert isinstance(DETECTORS.create(name), Detector)


def test_residual_matches_eqs_5_18_to_5_20_with_a_held_altimeter():
    det = ResidualDetector(w=(2.0, 0.5), j_th=0.2)
    det.update(AltitudeMeasurements(0.0, 0.50, 0.0, 0.50, t_r_s=0.0))
    d = det.update(AltitudeMeasurements(0.2, 0.58, 0.1, 0.50, t_r_s=0.2))
    r1, r2 = 0.08, 0.08 / 0.2 - 0.1
    assert d.residual == pytest.approx((r1, r2))
    assert d.j == pytest.approx(math.sqrt(2.0 * r1**2 + 0.5 * r2**2)) and d.fault
    held = det.update(AltitudeMeasurements(0.25, 0.58, 0.1, 0.50, t_r_s=0.2))
    assert held.residual == pytest.approx((r1, r2))  # rate of the held sample, not a spike/zero
    assert held.delta_rate_m_s == pytest.approx(r2)


def test_residual_full_weight_matrix_and_bad_input():
    det = ResidualDetector(w=[[1.0, 0.5], [0.5, 1.0]], j_th=0.1)
    d = det.update(AltitudeMeasurements(0.0, 0.6, -0.1, 0.5))
    assert d.j == pytest.approx(math.sqrt(0.01 + 2 * 0.5 * 0.1 * 0.1 + 0.01))
    with pytest.raises(ValueError, match="positive definite"):
        ResidualDetector(w=(1.0, -1.0))
    with pytest.raises(ValueError, match="j_th"):
        ResidualDetector(j_th=0.0)


@pytest.mark.parametrize("name", sorted(DETECTOR_FACTORIES))
@pytest.mark.parametrize("jitter", [False, True])
def test_no_false_alarm_on_noise_only(name: str, jitter: bool):
    t, flags, _ = run(
        DETECTOR_FACTORIES[name](), stream(lambda t: 0.0, np.random.default_rng(7), jitter=jitter)
    )
    assert not flags.any(), f"false alarms at t = {t[flags]}"


@pytest.mark.parametrize("name", sorted(DETECTOR_FACTORIES))
@pytest.mark.parametrize("jitter", [False, True])
def test_detects_a_bias_step(name: str, jitter: bool):
    t, flags, rates = run(
        DETECTOR_FACTORIES[name](), stream(step, np.random.default_rng(3), jitter=jitter)
    )
    onset = flags & (t >= 10.0) & (t < 10.6)
    assert onset.any(), "step not flagged within 0.6 s"
    assert not flags[t < 10.0].any() and not flags[t > 15.5].any()
    assert rates[onset].max() > 0.3  # an upward fault growing: positive rate for FTC 1


@pytest.mark.parametrize("name", sorted(DETECTOR_FACTORIES))
def test_detects_a_ramp(name: str):
    t, flags, rates = run(DETECTOR_FACTORIES[name](), stream(ramp, np.random.default_rng(5)))
    during = (t >= 10.0) & (t < 16.0)
    assert flags[during].mean() > 0.4
    assert not flags[t < 10.0].any()
    if name == "kalman":  # the KF estimates the ramp's rate (0.15 m/s) while it lasts
        rising = (t >= 11.0) & (t < 12.0)
        assert np.median(rates[rising]) == pytest.approx(0.15, abs=0.08)


def test_kalman_estimates_the_bias_itself():
    det = KalmanDetector()
    data = stream(step, np.random.default_rng(11))
    est = [det.update(m).delta_m for m, _ in data]
    t = np.array([m.t_s for m, _ in data])
    settled = (t > 12.0) & (t < 14.0)
    assert np.mean(np.array(est)[settled]) == pytest.approx(0.2, abs=0.02)


def test_kalman_rejects_bad_parameters():
    with pytest.raises(ValueError, match="alpha"):
        KalmanDetector(alpha=0.0)
    with pytest.raises(ValueError, match="sigma_r_m"):
        KalmanDetector(sigma_r_m=-1.0)
