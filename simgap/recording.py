"""The diagnosis as a rerun recording: every residual channel of every test log over time,
before and after the winning effect, beside the height above the floor.

Entity layout (timeline ``log_time`` in seconds of each log): ``<log>/<channel>/residual``,
``<log>/<channel>/after`` (when an effect of the verdict acts on that channel) and
``<log>/height_over_R``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr

from simgap.pipeline import GapReport, after_for

TIMELINE = "log_time"


def _send(rec: rr.RecordingStream, path: str, t: np.ndarray, values: np.ndarray) -> None:
    ok = np.isfinite(values)
    if ok.any():
        rec.send_columns(
            path,
            indexes=[rr.TimeColumn(TIMELINE, duration=t[ok])],
            columns=rr.Scalars.columns(scalars=values[ok]),
        )


def write_recording(report: GapReport, path: Path) -> Path:
    """Write ``path`` (.rrd) for the test logs of ``report``; returns ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("gebridge-diagnose")
    rec.save(path)
    radius = report.vehicle.airframe.rotor_radius_m
    for channel, flights in report.channels_test.items():
        fit = after_for(channel, report.diagnosis)
        for i, ch in enumerate(flights):
            log = Path(ch.log).stem
            _send(rec, f"{log}/{channel}/residual", ch.t, ch.residual)
            if fit is not None and i < len(fit.residual_after):
                after = np.asarray(fit.residual_after[i], dtype=float)
                if after.shape == ch.t.shape:
                    _send(rec, f"{log}/{channel}/after", ch.t, after)
            _send(rec, f"{log}/height_over_R", ch.t, ch.height_m / radius)
    rec.flush()
    rec.disconnect()
    return path
