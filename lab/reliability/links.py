"""``gcs reliability links``: the same flight over the links real drones have, side by side.

The built-in SITL (ArduPilot personality) runs in its own process in real time, as a vehicle
would; the camera comes as RTP straight to the ground station (images never share the
autopilot's link, docs/links.md). Links:

- ``direct``: UDP, the SITL to ``gcs fly``;
- ``router``: MAVProxy between them (``--master=tcp:... --out=udp:... --streamrate=-1``), when
  MAVProxy is installed (the GPL-3 ``mavproxy`` extra);
- ``serial``: a 921600-baud line (two pty pairs joined at the UART's pace, ``uart_wire``).

Each row: packets lost (sequence gaps of the vehicle's packets), setpoint latency p50 / p95
(frame complete -> setpoint sent), RMSE of the hold, and whether it landed. With several seeds
every link flies each of them (interleaved, so machine load hits all links alike) and a last
table gives each link's mean RMSE over the flights that completed their hold, against direct.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from core.settings import Settings
from gcs.app.fly import FlyRequest, fly_once
from lab.links.mavproxy import HAVE_MAVPROXY, MISSING, start_mavproxy, stop, wait_for_tcp
from lab.links.uart_wire import UartWire

LINKS = ("direct", "router", "serial")
SERIAL_BAUD = 921600
COLUMNS = ("link", "seed", "packets lost", "latency p50 / p95 [ms]", "RMSE [m]", "landed", "note")


def _free_port(kind: int = socket.SOCK_DGRAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _vehicle(tmp: Path, settings: Settings, url: str, video_port: int, seed: int) -> Any:
    camera = {"rtp_url": f"udp://127.0.0.1:{video_port}", "mavlink_images": False}
    vehicle = settings.model_copy(update={"camera": settings.camera.model_copy(update=camera)})
    tmp.mkdir(parents=True, exist_ok=True)
    config = tmp / "vehicle.yaml"
    config.write_text(yaml.safe_dump(vehicle.model_dump(mode="json")), encoding="utf-8")
    args = [sys.executable, "-m", "sitl", "--config", str(config), "--seed", str(seed)]
    args += ["--personality", "ardupilot", "--url", url, "--log-level", "WARNING"]
    log = (tmp / "sitl.log").open("wb")
    return subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT)


@contextlib.contextmanager
def _link(link: str, tmp: Path) -> Iterator[tuple[str, str, Any]]:
    """(vehicle URL, GCS URL, what to start once the vehicle runs) of ``link``."""
    if link == "direct":
        port = _free_port()
        yield f"udpout://127.0.0.1:{port}", f"udpin://127.0.0.1:{port}", None
    elif link == "router":
        master, out = _free_port(socket.SOCK_STREAM), _free_port()

        def router() -> Any:
            wait_for_tcp(master)
            args = (f"--out=udp:127.0.0.1:{out}", "--streamrate=-1")
            return start_mavproxy(tmp, f"tcp:127.0.0.1:{master}", *args)

        yield f"tcpin://127.0.0.1:{master}", f"udpin://127.0.0.1:{out}", router
    else:
        with UartWire(SERIAL_BAUD) as wire:
            yield f"serial://{wire.a_path}:{SERIAL_BAUD}", f"{wire.b_path},{SERIAL_BAUD}", None


def fly_link(settings: Settings, link: str, out: Path, seed: int) -> dict[str, Any]:
    """One flight over ``link``; its summary plus ``link``."""
    tmp = out / link
    tmp.mkdir(parents=True, exist_ok=True)
    video_port = _free_port()
    with _link(link, tmp) as (vehicle_url, gcs_url, start_router):
        vehicle = _vehicle(tmp, settings, vehicle_url, video_port, seed)
        router = None
        try:
            router = start_router() if start_router is not None else None
            req = FlyRequest("pd", seed, url=gcs_url, video=f"udp://:{video_port}", echo=False)
            result = asyncio.run(fly_once(settings, req, tmp / "run"))
        finally:
            if router is not None:
                stop(router)
            vehicle.terminate()
            vehicle.wait(10)
    return {"link": link, **result}


def completed_hold(r: dict[str, Any]) -> bool:
    """Flew its whole hold (not landed early by the guard) and landed."""
    events = r.get("events") or []
    return bool(r.get("landed")) and not any("safety guard lands" in e for e in events)


def row(r: dict[str, Any]) -> list[str]:
    def num(key: str, spec: str) -> str:
        value = r.get(key)
        return "n/a" if value is None else format(value, spec)

    events = r.get("events") or []
    guard = next((e.split(": ", 1)[1] for e in events if "safety guard lands" in e), "")
    note = r.get("skipped") or r.get("error") or guard
    return [
        r["link"],
        str(r.get("seed", "")),
        num("link_lost_packets", "d"),
        f"{num('median_latency_ms', '.1f')} / {num('p95_latency_ms', '.1f')}",
        num("rmse", ".4f"),
        "yes" if r.get("landed") else "no",
        note,
    ]


def mean_rmse_table(records: list[dict[str, Any]]) -> str:
    """Per link: its mean RMSE over the seeds every link flew through its hold (paired, so
    a seed one link lost to load does not weigh on the others), and the ratio to direct's."""
    flown = [r for r in records if "skipped" not in r]
    links = list(dict.fromkeys(r["link"] for r in flown))
    done = {(r["link"], r["seed"]): r["rmse"] for r in flown if completed_hold(r)}
    seeds = [s for s in dict.fromkeys(r["seed"] for r in flown)
             if all(done.get((link, s)) is not None for link in links)]  # fmt: skip
    means = {link: float(np.mean([done[(link, s)] for s in seeds])) if seeds else math.nan
             for link in links}  # fmt: skip
    base = means.get("direct", math.nan)
    lines = [f"Seeds every link completed: {', '.join(map(str, seeds)) or 'none'}", ""]
    lines += ["| link | mean RMSE [m] | vs direct |", "|---|---|---|"]
    lines += [f"| {link} | {m:.4f} | {m / base - 1.0:+.1%} |" for link, m in means.items()]
    return "\n".join(lines) + "\n"


def markdown(records: list[dict[str, Any]]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(row(r)) + " |" for r in records]
    return "\n".join(lines) + "\n\n" + mean_rmse_table(records)


def run_links(
    settings: Settings, out: Path, seed: int, links: list[str], seeds: int = 1
) -> list[dict[str, Any]]:
    """Fly ``links`` for seeds ``seed`` .. ``seed + seeds - 1`` (links interleaved per seed);
    results.md / results.json in ``out``."""
    records = []
    for s in range(seed, seed + seeds):
        for link in links:
            if link == "router" and not HAVE_MAVPROXY:
                records.append({"link": link, "seed": s, "skipped": MISSING})
                continue
            records.append(fly_link(settings, link, out / f"seed{s}", s))
            out.mkdir(parents=True, exist_ok=True)
            (out / "results.md").write_text(markdown(records), encoding="utf-8")
    (out / "results.json").write_text(json.dumps(records, indent=2, default=str), "utf-8")
    return records
