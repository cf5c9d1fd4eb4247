"""The ``gcs fly`` command."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from gcs.settings import ConfigError, load_settings

console = Console()


def _fmt(value: object, spec: str = ".4f") -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return format(value, spec) if isinstance(value, float) else str(value)


def fly(
    controller: Annotated[
        list[str] | None, typer.Option(help="pd | ftc1 | ftc2 | multi (repeatable)")
    ] = None,
    seed: Annotated[int | None, typer.Option(help="simulation seed (default: config seed)")] = None,
    url: Annotated[
        str | None, typer.Option(help="vehicle URL; default: start the built-in SITL")
    ] = None,
    video: Annotated[str | None, typer.Option(help="video source for a real vehicle")] = None,
    config: Annotated[Path | None, typer.Option(help="configuration file")] = None,
    speed: Annotated[float | None, typer.Option(help="built-in SITL speed factor")] = None,
    rerun: Annotated[str | None, typer.Option(help="off | file | spawn | connect")] = None,
    json_file: Annotated[Path | None, typer.Option("--json", help="write the runs as JSON")] = None,
) -> None:
    """Fly bebop-hover (Table 5.5 settings): PD then FTC 1 unless --controller is given."""
    from gcs.app.fly import FlyRequest, fly_all  # heavy (OpenCV, rerun): only when flying

    overrides: dict[str, object] = {}
    if speed is not None:
        overrides["clock.speed_factor"] = speed
    if rerun is not None:
        overrides["rerun.mode"] = rerun
    try:
        settings = load_settings(config, overrides)
    except ConfigError as err:
        console.print(f"[red]{err}[/red]", highlight=False)
        raise typer.Exit(2) from None
    seed_value = settings.seed if seed is None else seed
    requests = [FlyRequest(c, seed_value, url, video) for c in (controller or ["pd", "ftc1"])]
    runs = fly_all(settings, requests)
    table = Table(title="gcs fly: bebop-hover")
    for col in (
        "controller",
        "seed",
        "RMSE [m]",
        "precision",
        "recall",
        "SLAM ATE [m]",
        "latency [ms]",
        "landed",
    ):
        table.add_column(col)
    for r in runs:
        table.add_row(
            r["controller"],
            str(r["seed"]),
            _fmt(r.get("rmse")),
            _fmt(r.get("precision"), ".2f"),
            _fmt(r.get("recall"), ".2f"),
            _fmt(r.get("slam_ate")),
            _fmt(r.get("median_latency_ms"), ".1f"),
            str(r.get("landed")),
        )
    console.print(table)
    for r in runs:
        if r.get("error"):
            console.print(f"[red]{r['controller']}: {r['error']}[/red]")
        console.print(f"{r['controller']}: " + ", ".join(f"{k} {v}" for k, v in r["files"].items()))
    if json_file is not None:
        json_file.write_text(json.dumps({"runs": runs}, indent=2), encoding="utf-8")
        console.print(f"wrote {json_file}")
    if any(r.get("error") for r in runs):
        raise typer.Exit(1)
