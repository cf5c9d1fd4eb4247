"""The soak: one long ``gcs fly`` mission through the chaos proxy with a fault episode every
``period_s`` (a 0.7 s blackout, a black and a frozen camera second, on top of 2 % loss and
20±10 ms on the control link), sampling memory, CPU and queue sizes over time, then reading
the .tlog and the flight CSV back.

"Flat" is judged on the resident-memory slope [MB/h] fitted over the samples after the first
fifth of the run (start-up allocations excluded) and reported, not asserted here.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import json
import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from core.settings import Settings
from gcs.record.frame_file import FRAME_FILE
from lab.chaos.camera import IMAGE_IDS, CameraFaultSpec
from lab.chaos.proxy import ChaosProxy
from lab.chaos.spec import ChaosSpec, Window
from lab.reliability.flight import ChaosCase, fly_case
from lab.reliability.heap_stats import heap_stats
from lab.reliability.memory_trace import MemoryTrace
from lab.reliability.sampler import ProcessSampler, children

FIRST_EPISODE_S = 20.0


def soak_case(duration_s: float, period_s: float = 60.0) -> ChaosCase:
    """Fault episodes every ``period_s`` from :data:`FIRST_EPISODE_S` to ``duration_s``."""
    starts = np.arange(FIRST_EPISODE_S, duration_s, period_s)
    return ChaosCase(
        f"soak {duration_s:g} s, an episode every {period_s:g} s",
        ChaosSpec(
            drop=0.02,
            delay_s=0.02,
            jitter_s=0.01,
            blackouts=tuple(Window(float(t), 0.7) for t in starts),
            exempt_ids=IMAGE_IDS,
        ),
        CameraFaultSpec(
            black=tuple(Window(float(t) + 15.0, 1.0) for t in starts),
            freeze=tuple(Window(float(t) + 30.0, 1.0) for t in starts),
        ),
    )


@dataclass
class SoakSample:
    wall_s: float
    proxy_s: float  # the proxy's clock: wall time x the speed factor
    sim_s: float  # the flight's simulation time (its CSV's newest row; NaN before the first)
    rss_mb: dict[str, float]
    anon_mb: dict[str, float]  # the anonymous part of rss_mb: the heaps
    cpu: dict[str, float]
    asyncio_tasks: int
    gc_objects: int
    c_in_use_mb: float  # this process's C heap (lab.reliability.heap_stats)
    c_free_mb: float
    python_blocks: int
    proxy_in_flight: int
    tlog_bytes: int
    csv_bytes: int
    frames_bytes: int  # the side file (record.images: side_file)


@dataclass
class Sampling:
    """Samples every ``every_s`` [s, wall], each appended at once to ``lines`` (JSON lines), so a
    soak stopped before its end keeps what it measured. The samples stay in that file, not in
    memory: the sampler runs in the ground station's process, whose memory it measures (a list
    of them grew it by ~120 small objects per simulated minute)."""

    run_dir: Path
    every_s: float
    lines: Path
    trace: MemoryTrace | None = None

    async def run(self, proxy: ChaosProxy) -> None:
        sampler = ProcessSampler()
        t0 = time.monotonic()
        self.lines.write_text("", encoding="utf-8")
        while True:
            pids = {"gcs": os.getpid()}
            sitl = [p for p in children(os.getpid()) if _is_sitl(p)]
            if sitl:
                pids["sitl"] = sitl[0]
            got = sampler.sample(pids)
            sample = SoakSample(
                wall_s=time.monotonic() - t0,
                proxy_s=proxy.now_s(),
                sim_s=_newest_t_s(self.run_dir / "flight.csv"),
                rss_mb={k: v.rss_mb for k, v in got.items()},
                anon_mb={k: v.anon_mb for k, v in got.items()},
                cpu={k: v.cpu_fraction for k, v in got.items()},
                asyncio_tasks=len(asyncio.all_tasks()),
                gc_objects=len(gc.get_objects()),
                **asdict(heap_stats()),
                proxy_in_flight=sum(proxy.in_flight().values()),
                tlog_bytes=_size(self.run_dir / "flight.tlog"),
                csv_bytes=_size(self.run_dir / "flight.csv"),
                frames_bytes=_size(self.run_dir / FRAME_FILE),
            )
            with self.lines.open("a", encoding="utf-8") as f:
                f.write(json.dumps(asdict(sample)) + "\n")
            if self.trace is not None:
                self.trace.observe(sample.sim_s)
            await asyncio.sleep(self.every_s)

    def samples(self) -> list[SoakSample]:
        """Every sample taken so far, read back from ``lines``."""
        if not self.lines.is_file():
            return []
        text = self.lines.read_text(encoding="utf-8").splitlines()
        return [SoakSample(**json.loads(line)) for line in text if line.strip()]


def _is_sitl(pid: int) -> bool:
    try:
        return b"\0-m\0sitl\0" in Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False


def _newest_t_s(csv: Path, tail_bytes: int = 512) -> float:
    """The first column (t, simulation s) of the newest complete row of the flight CSV. A paced
    simulation runs slower than the proxy's clock, so growth per simulated minute needs it."""
    try:
        with csv.open("rb") as f:
            f.seek(max(0, f.seek(0, os.SEEK_END) - tail_bytes))
            lines = f.read().split(b"\n")
    except OSError:
        return math.nan
    for line in reversed(lines[1:-1]):  # the last piece may be a row still being written
        with contextlib.suppress(ValueError):
            return float(line.split(b",", 1)[0])
    return math.nan


def _size(path: Path) -> int:
    return path.stat().st_size if path.is_file() else 0


def slope_per_h(t_s: list[float], values: list[float], skip_fraction: float = 0.2) -> float:
    """Least-squares slope of ``values`` per hour over the samples after ``skip_fraction``."""
    t, v = np.asarray(t_s, float), np.asarray(values, float)
    keep = t >= t[-1] * skip_fraction if len(t) else t
    if keep.sum() < 3:
        return math.nan
    return float(np.polyfit(t[keep], v[keep], 1)[0] * 3600.0)


def check_logs(run_dir: Path) -> dict[str, Any]:
    """Read the flight CSV and .tlog back through the diagnoser's loaders."""
    from core.flightlog.importers import import_tlog
    from simgap.logs import load_log

    out: dict[str, Any] = {}
    for name, path in (("csv", run_dir / "flight.csv"), ("tlog", run_dir / "flight.tlog")):
        try:
            if name == "csv":
                log = load_log(path)
                t = log.columns["t"]
                out[name] = {"rows": len(t), "t_first_s": float(t[0]), "t_last_s": float(t[-1])}
            else:
                frame = import_tlog(path)
                out[name] = {"rows": len(frame), "duration_s": float(frame["t"].iloc[-1])}
        except Exception as err:  # an unreadable log is a soak finding, not a crash of the soak
            out[name] = {"error": f"{type(err).__name__}: {err}"}
    return out


def summarise(samples: list[SoakSample]) -> dict[str, Any]:
    t = [s.wall_s for s in samples]
    out: dict[str, Any] = {"samples": len(samples), "wall_s": t[-1] if t else 0.0}
    timed = [s for s in samples if math.isfinite(s.sim_s)]
    sim = [s.sim_s for s in timed]
    for proc in ("gcs", "sitl"):
        rss = [s.rss_mb.get(proc, math.nan) for s in samples]
        cpu = [s.cpu.get(proc, math.nan) for s in samples[1:]]
        ts = [s.wall_s for s in samples]
        ok = [i for i, r in enumerate(rss) if math.isfinite(r)]
        if not ok:
            continue
        flying = [s for s in timed if proc in s.rss_mb]
        out[proc] = {
            "rss_first_mb": rss[ok[0]],
            "rss_last_mb": rss[ok[-1]],
            "rss_max_mb": max(rss[i] for i in ok),
            "rss_slope_mb_per_h": slope_per_h([ts[i] for i in ok], [rss[i] for i in ok]),
            **{  # per simulated minute, after warm-up: all resident memory, and the heaps
                f"{key}_mb_per_sim_min": slope_per_h(
                    [s.sim_s for s in flying], [getattr(s, f"{key}_mb")[proc] for s in flying]
                )
                / 60.0
                for key in ("rss", "anon")
            },
            "cpu_mean": float(np.nanmean(cpu)) if cpu else math.nan,
        }
    for key in ("tlog_bytes", "frames_bytes", "csv_bytes"):  # recording growth after warm-up
        per_h = slope_per_h(sim, [getattr(s, key) / 1e6 for s in timed])
        out[key.replace("_bytes", "_mb_per_sim_min")] = per_h / 60.0
    for key in ("c_in_use_mb", "c_free_mb", "python_blocks"):  # the GCS's heap, after warm-up
        per_h = slope_per_h(sim, [getattr(s, key) for s in timed])
        out[f"{key.removesuffix('_mb')}_per_sim_min"] = per_h / 60.0
    for key in ("asyncio_tasks", "gc_objects", "proxy_in_flight"):
        values = [getattr(s, key) for s in samples]
        out[key] = {"first": values[0], "last": values[-1], "max": max(values)} if values else {}
    return out


async def soak(
    settings: Settings,
    out_dir: Path,
    seed: int,
    duration_s: float,
    sample_every_s: float = 10.0,
    trace_memory: bool = False,
) -> dict[str, Any]:
    """Fly a ``duration_s`` (simulation) hold with episodes; write ``soak.json``.
    ``trace_memory``: also where the Python memory grew between a fifth and nine tenths of the
    hold (:mod:`lab.reliability.memory_trace`; slows the ground station)."""
    settings = settings.model_copy(deep=True)
    settings.scenario.duration_s = duration_s
    run_dir = out_dir / "flight"
    out_dir.mkdir(parents=True, exist_ok=True)
    trace = MemoryTrace(0.2 * duration_s, 0.9 * duration_s) if trace_memory else None
    sampling = Sampling(run_dir, sample_every_s, out_dir / "soak-samples.jsonl", trace)
    try:
        record = await fly_case(
            settings, soak_case(duration_s), seed, run_dir, monitor=sampling.run
        )
    finally:
        if trace is not None:
            trace.stop()
    samples = sampling.samples()
    report = {
        "record": record.as_dict(),
        "summary": summarise(samples),
        "memory_growth": trace.growth() if trace is not None else {},
        "logs": check_logs(run_dir),
        "samples": [asdict(s) for s in samples],
        "speed_factor": settings.clock.speed_factor,
        "simulated_s": duration_s,
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "soak.json").write_text(json.dumps(report, indent=2, default=str), "utf-8")
    return report
