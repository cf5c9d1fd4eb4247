"""One ``gcs fly`` mission on the built-in SITL with the chaos proxy in between, and its record.

The SITL sends to the proxy, the proxy forwards to the GCS (``FlyRequest.url`` /
``FlyRequest.sitl_urls``). The record says what the bridge did under the faults: RMSE, frames
lost, setpoint gaps at the vehicle, the guard's and the SITL's failsafe actions and how long
after the first blackout they came, whether control resumed, whether it crashed, whether the
vehicle landed safely.
"""

from __future__ import annotations

import math
import re
import time
import traceback
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from gcs.app.builtin_sitl import free_udp_port
from gcs.app.fly import FlyRequest, fly_once
from gcs.chaos.camera import CameraFaults, CameraFaultSpec
from gcs.chaos.proxy import TO_GCS, TO_VEHICLE, ChaosProxy
from gcs.chaos.spec import ChaosSpec
from gcs.reliability.evidence import SetpointGaps, read_sitl_log, read_tlog, sim_time_of
from gcs.settings import Settings

SAFE_DESCENT_M_S = 1.0
"""Faster than this downwards (ground truth) is not a safe landing (2.5x the land speed)."""
_EVENT = re.compile(r"^t=(-?[\d.]+) s: (.*)$")


@dataclass(frozen=True, slots=True)
class ChaosCase:
    """A named set of link and camera faults (times in simulation seconds from proxy start)."""

    name: str
    link: ChaosSpec = field(default_factory=ChaosSpec)
    camera: CameraFaultSpec = field(default_factory=CameraFaultSpec)


@dataclass
class FlightRecord:
    case: str
    seed: int
    controller: str
    rmse_m: float | None = None
    frames_sent: int = 0
    frames_lost: int = 0
    setpoints_delivered: int = 0
    setpoint_gaps: int = 0
    max_setpoint_gap_s: float | None = None
    guard_actions: list[str] = field(default_factory=list)
    sitl_failsafes: list[str] = field(default_factory=list)
    guard_reaction_s: float | None = None
    sitl_reaction_s: float | None = None
    resumed: bool | None = None
    completed: bool = False
    crashed: bool = False
    error: str | None = None
    landed: bool = False
    landed_safely: bool = False
    max_descent_m_s: float | None = None
    wall_s: float = 0.0
    proxy: dict[str, dict[str, int]] = field(default_factory=dict)
    camera: dict[str, int] = field(default_factory=dict)
    events: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {k: _finite_or_none(v) for k, v in asdict(self).items()}


def _finite_or_none(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _parse_events(events: list[str]) -> list[tuple[float, str]]:
    out = []
    for e in events:
        m = _EVENT.match(e)
        if m is not None:
            out.append((float(m.group(1)), m.group(2)))
    return out


async def fly_case(
    settings: Settings, case: ChaosCase, seed: int, run_dir: Path, controller: str = "ftc1"
) -> FlightRecord:
    """Fly ``case`` once; never raises for what happens in the flight (it is recorded)."""
    speed = settings.clock.speed_factor
    spec = replace(case.link, time_scale=speed)
    gcs_port, proxy_port = free_udp_port(), free_udp_port()
    camera = CameraFaults(case.camera, np.random.default_rng([seed, 1]))
    gaps = SetpointGaps()
    proxy = await ChaosProxy.start(
        spec, seed, ("127.0.0.1", proxy_port), ("127.0.0.1", gcs_port), [camera], [gaps]
    )
    proxy_t0_unix = time.time()
    req = FlyRequest(
        controller,
        seed,
        url=f"udpin://127.0.0.1:{gcs_port}",
        sitl_urls=(f"udpout://127.0.0.1:{proxy_port}",),
    )
    record = FlightRecord(case.name, seed, controller)
    t0 = time.monotonic()
    result: dict[str, Any] = {}
    try:
        result = await fly_once(settings, req, run_dir)
    except Exception as err:  # a crash of the bridge is what we record
        record.crashed = True
        record.error = "".join(traceback.format_exception_only(err)).strip()
        (run_dir / "crash.txt").write_text(traceback.format_exc(), encoding="utf-8")
    finally:
        await proxy.close()
    record.wall_s = time.monotonic() - t0
    record.proxy = {d: proxy.stats[d].as_dict() for d in (TO_GCS, TO_VEHICLE)}
    record.camera = camera.stats.as_dict()
    _fill(record, result, settings, spec, camera, gaps, run_dir, proxy_t0_unix)
    return record


def _fill(
    record: FlightRecord,
    result: dict[str, Any],
    settings: Settings,
    spec: ChaosSpec,
    camera: CameraFaults,
    gaps: SetpointGaps,
    run_dir: Path,
    proxy_t0_unix: float,
) -> None:
    speed = settings.clock.speed_factor
    record.error = record.error or result.get("error")
    record.rmse_m = result.get("rmse")
    record.events = list(result.get("events") or [])
    events = _parse_events(record.events)
    record.guard_actions = [text for _, text in events if text.startswith("safety guard")]
    record.completed = any(text == "hold complete" for _, text in events)
    sitl = read_sitl_log(run_dir / "sitl.log")
    record.sitl_failsafes = [e.text for e in sitl if e.text.startswith("Failsafe")]
    tlog = read_tlog(run_dir / "flight.tlog")
    record.frames_sent = camera.stats.frames - camera.stats.stopped
    record.frames_lost = max(0, record.frames_sent - tlog.frames_complete)
    period_s = 1.0 / settings.safety.setpoint_rate_hz
    record.setpoints_delivered = len(gaps.times_s)
    record.setpoint_gaps, record.max_setpoint_gap_s = gaps.gaps(3.0 * period_s)
    record.max_descent_m_s = tlog.max_descent_m_s
    landed_by_sitl = any(e.text == "Landing detected" for e in sitl)
    record.landed = bool(result.get("landed")) or landed_by_sitl
    record.landed_safely = record.landed and (
        not math.isfinite(tlog.max_descent_m_s) or tlog.max_descent_m_s <= SAFE_DESCENT_M_S
    )
    if spec.blackouts:
        first = spec.blackouts[0]
        start = sim_time_of(sitl, proxy_t0_unix + first.start_s / speed, speed)
        end = sim_time_of(sitl, proxy_t0_unix + first.end_s / speed, speed)
        if start is not None and end is not None:
            record.guard_reaction_s = _first_after(
                [(t, x) for t, x in events if x.startswith("safety guard")], start
            )
            record.sitl_reaction_s = _first_after(
                [(e.sim_s, e.text) for e in sitl if e.text.startswith("Failsafe")], start
            )
            rows = _control_rows_after(run_dir / "flight.csv", end)
            record.resumed = rows > 0


def _first_after(stamped: list[tuple[float, str]], start_s: float) -> float | None:
    later = [t - start_s for t, _ in stamped if t >= start_s - 0.05]
    return min(later) if later else None


def _control_rows_after(csv_path: Path, t_s: float) -> int:
    """Rows of the flight CSV (vision-tracked control steps) later than ``t_s``."""
    import pandas as pd

    if not csv_path.is_file():
        return 0
    frame = pd.read_csv(csv_path)
    return int((frame["t"] > t_s).sum()) if "t" in frame and len(frame) else 0
