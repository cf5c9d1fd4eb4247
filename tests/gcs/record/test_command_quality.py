"""Command quality figures (gcs.record.command_quality) on signals whose answer is known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gcs.record.command_quality import command_quality, inner_loop_bandwidth_hz

RATE_HZ = 15.0  # the vision rate the outer loop commands at


def test_bandwidth_is_the_closed_form_minus_3_db_frequency() -> None:
    # |G(jw)|^2 = 1/2 with kp = ki = 10: w^4 - 120 w^2 - 100 = 0
    w = math.sqrt((120.0 + math.sqrt(120.0**2 + 400.0)) / 2.0)
    assert inner_loop_bandwidth_hz(10.0, 10.0) == pytest.approx(w / (2 * math.pi), rel=1e-3)
    assert inner_loop_bandwidth_hz(20.0, 10.0) > inner_loop_bandwidth_hz(10.0, 10.0)
    with pytest.raises(ValueError, match="kp > 0"):
        inner_loop_bandwidth_hz(0.0, 10.0)


def test_total_variation_and_clamp_time_of_a_triangle_wave() -> None:
    t = np.arange(0.0, 20.0, 1.0 / RATE_HZ)
    v = 0.6 * (2.0 * np.abs((t / 4.0) % 1.0 - 0.5) * 2.0 - 1.0)  # -0.6..0.6, period 4 s
    q = command_quality(t, np.clip(v, -0.5, 0.5), clamp_m_s=0.5, bandwidth_hz=1.75)
    # two 1.0 m/s swings per 4 s period once clipped: 0.5 m/s per s
    assert q.tv_m_s2 == pytest.approx(0.5, rel=0.03)
    # |v| >= 0.5 for 1/6 of each period
    assert q.clamp_fraction == pytest.approx(1.0 / 6.0, abs=0.03)
    assert q.clamp_s == pytest.approx(q.clamp_fraction * q.duration_s)


def test_power_above_the_bandwidth_sees_chatter_and_not_a_slow_manoeuvre() -> None:
    t = np.arange(0.0, 30.0, 1.0 / RATE_HZ)
    slow = 0.3 * np.sin(2 * np.pi * 0.2 * t)
    chatter = 0.1 * np.sin(2 * np.pi * 5.0 * t)
    smooth = command_quality(t, slow, 0.5, 1.75)
    rough = command_quality(t, slow + chatter, 0.5, 1.75)
    assert smooth.hf_rms_m_s < 0.005
    assert rough.hf_rms_m_s == pytest.approx(0.1 / math.sqrt(2.0), rel=0.1)
    assert rough.tv_m_s2 > 5 * smooth.tv_m_s2 and smooth.clamp_s == 0.0


def test_too_short_or_empty_windows_give_nan_not_an_error() -> None:
    q = command_quality(np.arange(3.0), np.zeros(3), 0.5, 1.75)
    assert math.isnan(q.tv_m_s2) and math.isnan(q.hf_rms_m_s)
    t = np.arange(0.0, 2.0, 0.1)
    v = np.where(t > 1.0, np.nan, 0.1)  # missing rows are skipped
    assert command_quality(t, v, 0.5, 1.75).tv_m_s2 == 0.0
    assert set(q.as_dict()) == {
        "cmd_tv_m_s2", "cmd_clamp_s", "cmd_clamp_fraction", "cmd_hf_rms_m_s", "cmd_duration_s",
    }  # fmt: skip
