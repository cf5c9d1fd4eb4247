"""Altimeter fault detectors: weighted residual (5.18-5.20) and the Kalman-filter variant."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from gcs.record.run_metrics import episodes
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


def descent(rng: np.random.Generator, delta: Callable[[float], float]) -> list:
    """Descend from 1 m at 0.5 m/s for 1 s, then hold; y_r held 0.2 s, vision 50 ms late."""
    out, t, t_pub, y_r = [], 0.0, -math.inf, 0.0

    def z_of(t: float) -> float:
        return 1.0 - 0.5 * min(t, 1.0)

    while t < 10.0:
        if t >= t_pub + 0.2 - 1e-9:
            t_pub, y_r = t, z_of(t) + delta(t) + rng.normal(0.0, 0.002)
        t_v = max(t - 0.05, 0.0)
        m = AltitudeMeasurements(
            t_s=t, y_r_m=y_r, y_i_m_s=-0.5 if t < 1.0 else 0.0,
            y_v_m=z_of(t_v) + rng.normal(0.0, 0.003), t_r_s=t_pub, t_v_s=t_v,
        )  # fmt: skip
        out.append((m, delta(t)))
        t += 0.0667
    return out


PRODUCT = {"delta_on_m": 0.05, "delta_off_m": 0.045, "alpha": None, "rate_time_constant_s": 0.1}


def test_kalman_aligns_held_and_late_samples_so_a_descent_is_no_fault():
    """y_r held up to 0.2 s (vision 50 ms late) is off by up to 7.5 cm at 0.5 m/s; the filter
    compares each sample with the state at its own sample time."""
    data = descent(np.random.default_rng(2), lambda t: 0.0)
    det = KalmanDetector(**PRODUCT)
    detections = [det.update(m) for m, _ in data]
    est = np.array([d.delta_m for d in detections])
    raw = np.array([m.y_r_m - m.y_v_m for m, _ in data])
    assert np.abs(raw).max() > 0.045  # what the unaligned residual r1 sees
    assert np.abs(est).max() < 0.025  # half the flag size
    assert not any(d.fault for d in detections)


def bump(t: float) -> float:
    """A downward fault: rises over 1 s to 0.15 m, holds, vanishes within 0.1 s at 7 s."""
    if t < 3.0 or t >= 7.1:
        return 0.0
    if t >= 7.0:
        return -0.15 * (7.1 - t) / 0.1
    return -0.15 * min((t - 3.0) / 1.0, 1.0)


def test_kalman_product_flag_is_one_episode_matching_the_truth():
    """Size hysteresis and the decaying rate model: one flag episode, no chatter near the
    threshold and no overshoot (re-flag) after the fast end of the fault."""
    data = descent(np.random.default_rng(4), bump)
    det = KalmanDetector(**PRODUCT)
    flags = np.array([det.update(m).fault for m, _ in data])
    truth = np.abs([d for _, d in data]) >= 0.05
    assert len(episodes(flags)) == 1
    assert (flags == truth).mean() > 0.9
    constant_rate = KalmanDetector(**{**PRODUCT, "rate_time_constant_s": math.inf})
    flags_cr = np.array([constant_rate.update(m).fault for m, _ in data])
    assert flags_cr.sum() >= flags.sum()  # extrapolating the end's rate only adds flags


def test_kalman_rate_for_ftc1_from_the_residual_is_r2():
    det = KalmanDetector(**PRODUCT, rate_from="residual")
    for m, _ in descent(np.random.default_rng(5), bump):
        d = det.update(m)
        assert d.delta_rate_m_s == d.residual[1]


def test_kalman_rejects_bad_hysteresis_and_gate():
    with pytest.raises(ValueError, match="delta_off_m"):
        KalmanDetector(delta_on_m=0.05, delta_off_m=0.06)
    with pytest.raises(ValueError, match="needs delta_on_m"):
        KalmanDetector(alpha=None)
    with pytest.raises(ValueError, match="rate_from"):
        KalmanDetector(rate_from="vision")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="rate_time_constant_s"):
        KalmanDetector(rate_time_constant_s=0.0)
