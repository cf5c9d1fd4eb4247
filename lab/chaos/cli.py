"""``gcs chaos``: the seeded UDP chaos proxy as a command (between a SITL and a GCS).

Example (the SITL sends to 14560, the GCS listens on 14540)::

    gcs chaos --listen 127.0.0.1:14560 --forward 127.0.0.1:14540 --drop 0.2 --dup 0.05 \\
        --reorder 0.05 --delay 20ms±10 --corrupt 0.01 --blackout 2s@30s --seed 1
    sitl --url udpout://127.0.0.1:14560 &  gcs fly --url udpin://127.0.0.1:14540
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import signal
from typing import TYPE_CHECKING, Annotated

import typer

from gcs.cli_console import make_console
from lab.chaos.spec import (
    ChaosSpec,
    ChaosSpecError,
    parse_address,
    parse_burst,
    parse_delay,
    parse_window,
)

if TYPE_CHECKING:
    from lab.chaos.camera import CameraFaultSpec

console = make_console()


def build_spec(
    drop: float,
    dup: float,
    reorder: float,
    delay: str,
    corrupt: float,
    blackout: list[str],
    burst: str | None,
    time_scale: float,
) -> ChaosSpec:
    delay_s, jitter_s = parse_delay(delay)
    burst_rate_hz, burst_s = parse_burst(burst) if burst else (0.0, 0.2)
    return ChaosSpec(
        drop=drop,
        burst_rate_hz=burst_rate_hz,
        burst_s=burst_s,
        dup=dup,
        reorder=reorder,
        delay_s=delay_s,
        jitter_s=jitter_s,
        corrupt=corrupt,
        blackouts=tuple(parse_window(b) for b in blackout),
        time_scale=time_scale,
    )


async def _serve(
    spec: ChaosSpec,
    camera: CameraFaultSpec,
    seed: int,
    listen: tuple[str, int],
    forward: tuple[str, int],
    duration_s: float,
) -> dict[str, object]:
    import numpy as np

    from lab.chaos.camera import CameraFaults
    from lab.chaos.proxy import DIRECTIONS, ChaosProxy

    faults = CameraFaults(camera, np.random.default_rng([seed, 1]))
    filters = [] if camera.clean else [faults]
    proxy = await ChaosProxy.start(spec, seed, listen, forward, filters)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    console.print(f"chaos proxy {listen[0]}:{listen[1]} -> {forward[0]}:{forward[1]}, seed {seed}")
    with contextlib.suppress(TimeoutError):
        await asyncio.wait_for(stop.wait(), None if math.isinf(duration_s) else duration_s)
    await proxy.close()
    out: dict[str, object] = {d: proxy.stats[d].as_dict() for d in DIRECTIONS}
    if filters:
        out["camera"] = faults.stats.as_dict()
    return out


def chaos(
    listen: Annotated[str, typer.Option(help="HOST:PORT the vehicle sends to")],
    forward: Annotated[str, typer.Option(help="HOST:PORT of the GCS (its udpin)")],
    drop: Annotated[float, typer.Option(help="loss probability per datagram")] = 0.0,
    dup: Annotated[float, typer.Option(help="duplicate probability")] = 0.0,
    reorder: Annotated[float, typer.Option(help="probability a datagram is overtaken")] = 0.0,
    delay: Annotated[str, typer.Option(help="latency, e.g. 20ms±10 (order kept)")] = "0",
    corrupt: Annotated[float, typer.Option(help="probability one byte is flipped")] = 0.0,
    blackout: Annotated[
        list[str] | None, typer.Option(help="DURATION@START, e.g. 2s@30s (repeatable)")
    ] = None,
    burst: Annotated[
        str | None, typer.Option(help="RATE[:DURATION]: loss bursts per s, mean length")
    ] = None,
    camera_freeze: Annotated[list[str] | None, typer.Option(help="DURATION@START")] = None,
    camera_black: Annotated[list[str] | None, typer.Option(help="DURATION@START")] = None,
    camera_stop: Annotated[list[str] | None, typer.Option(help="DURATION@START")] = None,
    camera_chunk_loss: Annotated[float, typer.Option(help="image chunk loss probability")] = 0.0,
    time_scale: Annotated[
        float, typer.Option(help="SITL speed factor: the times above are simulation time")
    ] = 1.0,
    seed: Annotated[int, typer.Option(help="random seed (same seed, same fates)")] = 0,
    duration: Annotated[float, typer.Option(help="stop after S wall seconds")] = math.inf,
) -> None:
    """Forward UDP between a vehicle and a GCS with seeded loss, delay, corruption, blackouts
    and camera faults; prints the counts per direction as JSON when stopped."""
    from lab.chaos.camera import CameraFaultSpec  # OpenCV: only when the proxy runs

    try:
        spec = build_spec(drop, dup, reorder, delay, corrupt, blackout or [], burst, time_scale)
        camera = CameraFaultSpec(
            freeze=tuple(parse_window(w, "camera-freeze") for w in camera_freeze or []),
            black=tuple(parse_window(w, "camera-black") for w in camera_black or []),
            stop=tuple(parse_window(w, "camera-stop") for w in camera_stop or []),
            chunk_loss=camera_chunk_loss,
        )
        addresses = parse_address(listen, "listen"), parse_address(forward, "forward")
    except ChaosSpecError as err:
        console.print(f"[red]{err}[/red]", highlight=False)
        raise typer.Exit(2) from None
    try:
        stats = asyncio.run(_serve(spec, camera, seed, *addresses, duration))
    except OSError as err:
        console.print(f"[red]{err}[/red]", highlight=False)
        raise typer.Exit(2) from None
    print(json.dumps(stats, indent=2))


def register(app: typer.Typer) -> None:
    app.command("chaos")(chaos)
