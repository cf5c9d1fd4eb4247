"""The ``gcs replay`` command."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

console = Console(soft_wrap=True)


def replay(
    tlog: Annotated[Path, typer.Argument(help="flight.tlog of a gcs fly run")],
    controller: Annotated[
        str | None, typer.Option(help="law to rerun (default: the flight's, from summary.json)")
    ] = None,
    detector: Annotated[
        str | None, typer.Option(help="detector plugin instead of the law's (e.g. kalman)")
    ] = None,
    seed: Annotated[int | None, typer.Option(help="default: the flight's seed")] = None,
    config: Annotated[
        Path | None, typer.Option(help="settings (default: gcs-config.yaml beside the .tlog)")
    ] = None,
    truth: Annotated[
        str | None,
        typer.Option(
            help="scoring truth: sim (SIM_STATE, default), ATT_POS_MOCAP or "
            "VISION_POSITION_ESTIMATE in the .tlog, or a CSV (t, x, y, z; z up)"
        ),
    ] = None,
    out: Annotated[Path | None, typer.Option(help="output directory")] = None,
) -> None:
    """Feed a recorded flight's frames and telemetry through SLAM, detector and controller again
    (no vehicle); with the flight's own law it reproduces the recorded setpoints."""
    from core.settings import ConfigError
    from gcs.replay.replay import ReplayError
    from gcs.replay.run import ReplayRequest
    from gcs.replay.run import replay as run_replay
    from gcs.replay.truth import TruthError

    out_dir = out or tlog.parent / f"replay-{time.strftime('%Y%m%d-%H%M%S')}"
    req = ReplayRequest(tlog, out_dir, controller, detector, seed, config, truth)
    try:
        r = run_replay(req)
    except (ReplayError, TruthError, ConfigError, ValueError) as err:
        console.print(str(err), style="red", markup=False, highlight=False)
        raise typer.Exit(2) from None
    rep = r["replay"]
    exact = not rep["frames_recorded_as_jpeg"]
    console.print(
        f"replayed {rep['frames_processed']} frames of {tlog} with {r['controller']}"
        + (f" + detector {r['detector']}" if r["detector"] else "")
    )
    if rep["open_loop"]:
        console.print("open loop: the vehicle's motion is the recorded flight's")
    else:
        verdict = "reproduced" if rep["reproduces_recording"] else "NOT reproduced"
        if not exact:
            verdict += " (approximate: the video frames were recorded as JPEG)"
        console.print(
            f"setpoints {verdict}: {rep['setpoints_compared']} compared, "
            f"{rep['setpoints_differing']} differ by more than {rep['tolerance']:g}, "
            f"max |diff| {rep['max_abs_setpoint_diff']:.3g}"
        )
    for key in ("rmse", "rmse_vs_slam", "precision", "recall"):
        if r.get(key) is not None:
            console.print(f"{key}: {r[key]:.4f}")
    console.print(f"RMSE measured against: {r.get('rmse_against')}")
    console.print(", ".join(f"{k} {v}" for k, v in r["files"].items()))
    if not rep["open_loop"] and exact and not rep["reproduces_recording"]:
        raise typer.Exit(1)
