"""What ``gcs fly`` tells its user during a flight: events, every STATUSTEXT of the vehicle and
a live status line (phase, y_r, z_vision, J and fault flag, setpoint, latency, frame rate)
about once a second, on the console and in the GCS log file beside the ``.tlog``."""

from __future__ import annotations

import itertools
import logging
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

SEVERITY = ("EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING", "NOTICE", "INFO", "DEBUG")
_IDS = itertools.count()


@dataclass(frozen=True, slots=True)
class StatusSample:
    """One status line; None where a value is not known yet."""

    t_s: float
    phase: str
    y_r_m: float | None = None
    z_vision_m: float | None = None
    j: float | None = None
    fault: bool | None = None
    vz_cmd_m_s: float | None = None
    latency_ms: float | None = None
    frame_rate_hz: float | None = None

    def line(self) -> str:
        def f(v: float | None, spec: str) -> str:
            return "-" if v is None or not math.isfinite(v) else format(v, spec)

        fault = "-" if self.fault is None else ("FAULT" if self.fault else "ok")
        return (
            f"t={self.t_s:7.2f} s  {self.phase:<12} y_r={f(self.y_r_m, '.3f')} "
            f"z_vis={f(self.z_vision_m, '.3f')} J={f(self.j, '.3f')} {fault:<5} "
            f"vz_cmd={f(self.vz_cmd_m_s, '+.3f')} lat={f(self.latency_ms, '.0f')} ms "
            f"frames={f(self.frame_rate_hz, '.1f')}/s"
        )


class FlightConsole:
    """Console + log file; a status line is :meth:`due` every ``period_wall_s``."""

    def __init__(
        self, log_path: Path | None, echo: bool = True, period_wall_s: float = 1.0
    ) -> None:
        self.log_path = log_path
        self.period_wall_s = period_wall_s
        self._last_wall_s = -math.inf
        self._log = logging.getLogger(f"gcs.fly.{next(_IDS)}")
        self._log.setLevel(logging.INFO)
        self._log.propagate = False
        fmt = logging.Formatter("%(asctime)s %(levelname)s %(message)s")
        self._handlers: list[logging.Handler] = []
        if log_path is not None:
            self._handlers.append(logging.FileHandler(log_path, encoding="utf-8"))
        if echo:
            self._handlers.append(logging.StreamHandler(sys.stdout))
        for h in self._handlers:
            h.setFormatter(fmt)
            self._log.addHandler(h)

    def event(self, text: str, level: str = "INFO") -> None:
        self._log.log(logging.getLevelName(level) if level != "WARN" else logging.WARNING, text)

    def vehicle_text(self, severity: int, text: str) -> None:
        name = SEVERITY[severity] if 0 <= severity < len(SEVERITY) else str(severity)
        level = logging.WARNING if severity <= 4 else logging.INFO
        self._log.log(level, "vehicle %s: %s", name, text)

    def due(self) -> bool:
        """A status line is due (``period_wall_s`` since the last one)."""
        return time.monotonic() - self._last_wall_s >= self.period_wall_s

    def status(self, sample: StatusSample) -> None:
        self._last_wall_s = time.monotonic()
        self._log.info("%s", sample.line())

    def close(self) -> None:
        for h in self._handlers:
            self._log.removeHandler(h)
            h.close()
