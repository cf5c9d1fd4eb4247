"""Soak benchmark: a long ``gcs fly`` hold through the chaos proxy with a fault episode every
minute of the proxy's clock (wall x speed: a paced simulation runs slower and meets more of
them per simulated minute; 0.7 s blackout, black and frozen camera seconds, 2 % loss and
20±10 ms on the control link), sampling memory, CPU, asyncio tasks, live objects and proxy
queues over time.

    python benchmarks/bench_soak.py --minutes 30 --speed 2 --out runs/soak [--images side_file]
        [--gcs-latency-ms 15] [--trace-memory]

Prints the figures over time and, as ratios against the first sample after warm-up (the
baseline of the same run), the end/baseline resident memory of the GCS and of the SITL, and
the fitted memory slopes [MB/h], and how fast the recording grows per simulated minute (.tlog,
side file, CSV). Also reads the .tlog and flight CSV back. Writes soak.json at the end and each
sample as it is taken to soak-samples.jsonl (a soak stopped early keeps those).
"""

from __future__ import annotations

import argparse
import asyncio
import math
from pathlib import Path

from core.settings import load_settings
from lab.reliability.soak import soak


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--minutes", type=float, default=30.0, help="simulated minutes of hold")
    p.add_argument("--speed", type=float, default=2.0, help="SITL speed factor")
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--every", type=float, default=10.0, help="sampling period [wall s]")
    p.add_argument("--out", type=Path, default=Path("runs/soak"))
    p.add_argument("--images", choices=("tlog", "side_file"), default="tlog",
                   help="record.images: frames inside the .tlog or in flight.mjpeg")  # fmt: skip
    p.add_argument("--gcs-latency-ms", type=float, default=None,
                   help="pace the SITL: it waits this long (simulation) for each frame's "
                   "answer: a loaded machine slows the soak instead of starving its setpoints",
                   )  # fmt: skip
    p.add_argument("--trace-memory", action="store_true",
                   help="tracemalloc: the allocation sites that grew most (slows the GCS)",
                   )  # fmt: skip
    a = p.parse_args()
    overrides = {"clock.speed_factor": a.speed, "rerun.mode": "off", "record.images": a.images}
    if a.gcs_latency_ms is not None:
        overrides["clock.gcs_latency_s"] = a.gcs_latency_ms / 1000.0
    settings = load_settings(overrides=overrides)
    report = asyncio.run(
        soak(settings, a.out, a.seed, a.minutes * 60.0, a.every, trace_memory=a.trace_memory)
    )
    samples = report["samples"]
    print(f"{'wall [s]':>8} {'proxy [s]':>9} {'sim [s]':>8} {'GCS MB':>7} {'SITL MB':>7} "
          f"{'GCS cpu':>7} {'SITL cpu':>8} {'tasks':>5} {'objects':>8} {'queued':>6}")  # fmt: skip
    for s in samples:
        rss, cpu = s["rss_mb"], s["cpu"]
        print(
            f"{s['wall_s']:8.0f} {s['proxy_s']:9.0f} {s['sim_s']:8.0f} "
            f"{rss.get('gcs', math.nan):7.1f} {rss.get('sitl', math.nan):7.1f} "
            f"{cpu.get('gcs', math.nan):7.2f} "
            f"{cpu.get('sitl', math.nan):8.2f} {s['asyncio_tasks']:5d} {s['gc_objects']:8d} "
            f"{s['proxy_in_flight']:6d}"
        )
    summary = report["summary"]
    warm = max(1, len(samples) // 5)
    for proc in ("gcs", "sitl"):
        if proc not in summary:
            continue
        base = samples[warm]["rss_mb"].get(proc, math.nan)
        last = summary[proc]["rss_last_mb"]
        print(
            f"{proc}: RSS end/baseline {last / base:.3f} ({base:.1f} -> {last:.1f} MB), "
            f"slope {summary[proc]['rss_slope_mb_per_h']:+.1f} MB/h, per simulated minute "
            f"{summary[proc]['rss_mb_per_sim_min']:+.3f} MB (heaps "
            f"{summary[proc]['anon_mb_per_sim_min']:+.3f} MB), "
            f"mean CPU {100 * summary[proc]['cpu_mean']:.0f} % of a core"
        )
    print(
        "GCS heap per simulated minute (after warm-up): C in use "
        f"{summary['c_in_use_per_sim_min']:+.3f} MB, C free {summary['c_free_per_sim_min']:+.3f} "
        f"MB, Python small objects {summary['python_blocks_per_sim_min']:+.0f} blocks"
    )
    print(
        "recording per simulated minute (after warm-up): "
        f".tlog {summary['tlog_mb_per_sim_min']:.2f} MB, side file "
        f"{summary['frames_mb_per_sim_min']:.2f} MB, CSV {summary['csv_mb_per_sim_min']:.2f} MB"
    )
    rec = report["record"]
    print(
        f"flight: completed={rec['completed']} crashed={rec['crashed']} "
        f"landed_safely={rec['landed_safely']} guard={len(rec['guard_actions'])} events, "
        f"SITL failsafes={len(rec['sitl_failsafes'])}, frames lost {rec['frames_lost']}/"
        f"{rec['frames_sent']}"
    )
    print(f"logs read back: {report['logs']}")
    growth = report["memory_growth"]
    if growth:
        print(
            f"traced Python memory (sim {growth['sim_s'][0]:.0f} -> {growth['sim_s'][1]:.0f} s): "
            f"{1e3 * growth['traced_mb_per_sim_min']:+.1f} kB per simulated minute; top sites:"
        )
        for site in growth["sites"]:
            print(f"  {site['kb_per_sim_min']:+8.1f} kB/min {site['blocks_diff']:+6d} blocks  "
                  + " <- ".join(reversed(site["stack"])))  # fmt: skip


if __name__ == "__main__":
    main()
