"""How rough a flight's vertical-speed command was, beside how accurate it was.

Three figures of the commanded v_z [m/s] over a window of outer-loop rows (vehicle time):

- ``tv_m_s2``: total variation per second, sum |v[k+1] - v[k]| / window duration [m/s per s]
  (a smooth law moves its command little per second; a chattering one a lot);
- ``clamp_s`` / ``clamp_fraction``: time the command sat at the safety guard's clamp
  (|v| >= clamp - 1 mm/s), counted per row for the time until the next row [s, share];
- ``hf_rms_m_s``: RMS of the command above the inner loop's bandwidth [m/s], from a Welch
  spectrum of the command (linearly detrended, rows resampled onto a uniform grid): what
  the autopilot cannot follow anyway and only excites the attitude and the motors.

The inner loop's bandwidth is the -3 dB frequency of the autopilot's fault-free vertical-speed
PI closed loop, G(s) = (kp s + ki) / (s^2 + kp s + ki) (``plugins.controllers.inner_model``;
kp = ki = 10 gives 1.5 Hz).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy import signal

CLAMP_TOLERANCE_M_S = 1e-3
MIN_ROWS = 8


def inner_loop_bandwidth_hz(kp: float, ki: float) -> float:
    """-3 dB frequency [Hz] of G(s) = (kp s + ki) / (s^2 + kp s + ki) (kp > 0, ki >= 0)."""
    if not kp > 0.0 or not ki >= 0.0:
        raise ValueError(f"inner loop gains must be kp > 0, ki >= 0; got {kp}, {ki}")
    w = np.logspace(-3, 4, 20_000)  # rad/s
    _, h = signal.freqs([kp, ki], [1.0, kp, ki], worN=w)
    below = np.nonzero(np.abs(h) < 1.0 / math.sqrt(2.0))[0]
    return float(w[below[0]] / (2.0 * math.pi)) if below.size else math.inf


@dataclass(frozen=True, slots=True)
class CommandQuality:
    """See the module; NaN when the window has fewer than ``MIN_ROWS`` finite rows."""

    tv_m_s2: float
    clamp_s: float
    clamp_fraction: float
    hf_rms_m_s: float
    duration_s: float

    def as_dict(self, prefix: str = "cmd_") -> dict[str, float]:
        return {prefix + k: v for k, v in asdict(self).items()}


NO_QUALITY = CommandQuality(math.nan, math.nan, math.nan, math.nan, 0.0)


def command_quality(
    t_s: np.ndarray, vz_m_s: np.ndarray, clamp_m_s: float, bandwidth_hz: float
) -> CommandQuality:
    """The figures of the commands ``vz_m_s`` sent at vehicle times ``t_s`` (increasing)."""
    ok = np.isfinite(t_s) & np.isfinite(vz_m_s)
    t, v = np.asarray(t_s, float)[ok], np.asarray(vz_m_s, float)[ok]
    if t.size < MIN_ROWS or not t[-1] > t[0]:
        return NO_QUALITY
    duration = float(t[-1] - t[0])
    held = np.diff(t)  # each row's command is in force until the next row
    at_clamp = np.abs(v[:-1]) >= clamp_m_s - CLAMP_TOLERANCE_M_S
    clamp_s = float(np.sum(held[at_clamp]))
    return CommandQuality(
        tv_m_s2=float(np.sum(np.abs(np.diff(v)))) / duration,
        clamp_s=clamp_s,
        clamp_fraction=clamp_s / duration,
        hf_rms_m_s=_rms_above(t, v, bandwidth_hz),
        duration_s=duration,
    )


def _rms_above(t: np.ndarray, v: np.ndarray, f_hz: float) -> float:
    """RMS [m/s] of ``v`` in the band above ``f_hz`` (Welch, 4 s segments at most)."""
    fs = 1.0 / float(np.median(np.diff(t)))
    grid = np.arange(t[0], t[-1], 1.0 / fs)
    u = np.interp(grid, t, v)
    nper = min(len(u), max(MIN_ROWS, int(4.0 * fs)))
    f, psd = signal.welch(u, fs=fs, nperseg=nper, detrend="linear")
    band = f > f_hz
    if not band.any():
        return 0.0
    df = f[1] - f[0]
    return math.sqrt(float(np.sum(psd[band])) * df)
