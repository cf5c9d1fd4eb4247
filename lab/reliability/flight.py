"""One ``gcs fly`` mission on the built-in SITL with the chaos proxy in between (on
its own thread), and its record.

The SITL sends to the proxy, the proxy forwards to the GCS (``FlyRequest.url`` /
``FlyRequest.sitl_urls``). The record says what the bridge did under the faults: RMSE, frames
lost, setpoint gaps at the vehicle, the guard's and the SITL's failsafe actions and how long
after each blackout they came, whether control resumed, whether it crashed, whether the
vehicle landed safely.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import re
import time
import traceback
from collections.abc import Callable, Coroutine
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from core.settings import Settings
from gcs.app.builtin_sitl import free_udp_port
from gcs.app.flight_data import FlightResult
from gcs.app.fly import FlyRequest, fly_once
from lab.chaos.camera import CameraFaults, CameraFaultSpec
from lab.chaos.proxy import TO_GCS, TO_VEHICLE, ChaosProxy, ProxyThread
from lab.chaos.spec import ChaosSpec
from lab.reliability.evidence import SetpointGaps, read_sitl_log, read_tlog, sim_time_of

SAFE_TOUCHDOWN_M_S = 1.0
"""A faster ground-truth descent near the ground (2.5x the land speed) is not a safe landing."""
ON_GROUND_M = 0.2
"""The last ground-truth height in the .tlog below this: the vehicle is on the ground (it may
never have taken off)."""
REACTION_WINDOW_S = 10.0
"""Events up to this long after a blackout's end (or until the next one) belong to it."""
_EVENT = re.compile(r"^t=(-?[\d.]+) s: (.*)$")


@dataclass(frozen=True, slots=True)
class ChaosCase:
    """A named set of link and camera faults (times in simulation seconds from proxy start)."""

    name: str
    link: ChaosSpec = field(default_factory=ChaosSpec)
    camera: CameraFaultSpec = field(default_factory=CameraFaultSpec)


@dataclass(frozen=True, slots=True)
class BlackoutOutcome:
    """What followed one blackout; times [s] in vehicle time, delays from its start."""

    start_s: float
    duration_s: float
    guard_s: float | None  # the GCS guard started holding
    guard_land_s: float | None  # the GCS guard latched landing
    sitl_s: float | None  # the SITL's failsafe hold
    sitl_land_s: float | None  # the SITL's failsafe landing
    resumed: bool | None  # the guard gave control back after it (None: it never held)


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
    blackouts: list[BlackoutOutcome] = field(default_factory=list)
    completed: bool = False
    crashed: bool = False
    error: str | None = None
    landed: bool = False
    landed_safely: bool = False
    touchdown_descent_m_s: float | None = None
    p95_latency_ms: float | None = None  # frame -> setpoint of the GCS's loop [ms, wall]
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


Monitor = Callable[[ChaosProxy], Coroutine[Any, Any, None]]


async def fly_case(
    settings: Settings,
    case: ChaosCase,
    seed: int,
    run_dir: Path,
    controller: str = "ftc1",
    monitor: Monitor | None = None,
) -> FlightRecord:
    """Fly ``case`` once; never raises for what happens in the flight (it is recorded).
    ``monitor(proxy)`` runs beside the flight and is cancelled after it (e.g. a sampler)."""
    speed = settings.clock.speed_factor
    spec = replace(case.link, time_scale=speed)
    gcs_port, proxy_port = free_udp_port(), free_udp_port()
    camera = CameraFaults(case.camera, np.random.default_rng([seed, 1]))
    gaps = SetpointGaps(longer_than_s=3.0 / settings.safety.setpoint_rate_hz)  # 3 periods
    runner = await ProxyThread.start(
        spec, seed, ("127.0.0.1", proxy_port), ("127.0.0.1", gcs_port), [camera], [gaps]
    )
    proxy = runner.proxy
    assert proxy is not None
    req = FlyRequest(
        controller,
        seed,
        url=f"udpin://127.0.0.1:{gcs_port}",
        sitl_urls=(f"udpout://127.0.0.1:{proxy_port}",),
    )
    record = FlightRecord(case.name, seed, controller)
    t0 = time.monotonic()
    result: FlightResult = {}
    watcher = asyncio.create_task(monitor(proxy)) if monitor is not None else None
    try:
        result = await fly_once(settings, req, run_dir)
    except Exception as err:  # a crash of the bridge is what we record
        record.crashed = True
        record.error = "".join(traceback.format_exception_only(err)).strip()
        (run_dir / "crash.txt").write_text(traceback.format_exc(), encoding="utf-8")
    finally:
        if watcher is not None:
            watcher.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await watcher
        await runner.close()
    record.wall_s = time.monotonic() - t0
    record.proxy = {d: proxy.stats[d].as_dict() for d in (TO_GCS, TO_VEHICLE)}
    record.camera = camera.stats.as_dict()
    _fill(record, result, settings, spec, camera, gaps, run_dir, proxy.t0_unix_s)
    return record


def _fill(
    record: FlightRecord,
    result: FlightResult,
    settings: Settings,
    spec: ChaosSpec,
    camera: CameraFaults,
    gaps: SetpointGaps,
    run_dir: Path,
    proxy_t0_unix: float | None,
) -> None:
    speed = settings.clock.speed_factor
    record.error = record.error or result.get("error")
    record.rmse_m = result.get("rmse")
    record.p95_latency_ms = result.get("p95_latency_ms")
    record.events = list(result.get("events") or [])
    events = _parse_events(record.events)
    record.guard_actions = [text for _, text in events if text.startswith("safety guard")]
    record.completed = any(text == "hold complete" for _, text in events)
    sitl = read_sitl_log(run_dir / "sitl.log")
    record.sitl_failsafes = [e.text for e in sitl if e.text.startswith("Failsafe")]
    tlog = read_tlog(run_dir / "flight.tlog")
    record.frames_sent = camera.stats.frames - camera.stats.stopped
    record.frames_lost = max(0, record.frames_sent - tlog.frames_complete)
    record.setpoints_delivered = gaps.delivered
    record.setpoint_gaps, record.max_setpoint_gap_s = gaps.long_gaps, gaps.max_gap_s
    record.touchdown_descent_m_s = tlog.touchdown_descent_m_s
    landed_by_sitl = any(e.text == "Landing detected" for e in sitl)
    on_ground = tlog.final_height_m is not None and tlog.final_height_m < ON_GROUND_M
    record.landed = bool(result.get("landed")) or landed_by_sitl or on_ground
    record.landed_safely = record.landed and (
        not math.isfinite(tlog.touchdown_descent_m_s)
        or tlog.touchdown_descent_m_s <= SAFE_TOUCHDOWN_M_S
    )
    guard_all = [(t, x) for t, x in events if x.startswith("safety guard")]
    failsafes_all = [(e.sim_s, e.text) for e in sitl if e.text.startswith("Failsafe")]
    windows = sorted(spec.blackouts, key=lambda w: w.start_s) if proxy_t0_unix else []
    for k, w in enumerate(windows):
        assert proxy_t0_unix is not None  # windows is empty otherwise
        start = sim_time_of(sitl, proxy_t0_unix + w.start_s / speed, speed)
        end = sim_time_of(sitl, proxy_t0_unix + w.end_s / speed, speed)
        if start is None or end is None:
            continue
        until = end + REACTION_WINDOW_S
        if k + 1 < len(windows):
            until = min(until, start + windows[k + 1].start_s - w.start_s)
        guard = [(t, x) for t, x in guard_all if t < until]
        failsafes = [(t, x) for t, x in failsafes_all if t < until]
        guard_s = _first_after(guard, start, "holds")
        resumed = any(t >= end and "resumes" in x for t, x in guard)
        record.blackouts.append(
            BlackoutOutcome(
                start_s=start,
                duration_s=end - start,
                guard_s=guard_s,
                guard_land_s=_first_after(guard, start, "lands"),
                sitl_s=_first_after(failsafes, start, "holding"),
                sitl_land_s=_first_after(failsafes, start, "landing"),
                resumed=None if guard_s is None else resumed,
            )
        )
    if record.blackouts:
        first = record.blackouts[0]
        record.guard_reaction_s, record.sitl_reaction_s = first.guard_s, first.sitl_s
        record.resumed = first.resumed


def _first_after(stamped: list[tuple[float, str]], start_s: float, word: str) -> float | None:
    """Delay [s] from ``start_s`` to the first event containing ``word`` (at most one log
    rounding step early), None if there is none."""
    later = [t - start_s for t, x in stamped if t >= start_s - 0.05 and word in x]
    return min(later) if later else None
