"""``gcs reliability matrix`` and ``soak`` (chaos flights on the built-in SITL) and ``links``
(the same flight over UDP, a router and a serial line)."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path
from typing import Annotated, Any

import typer

from core.settings import Settings
from gcs.cli_console import make_console, settings_or_exit

console = make_console()
reliability_app = typer.Typer(no_args_is_help=True, help="Chaos matrix and soak flights.")


def _settings(config: Path | None, speed: float, hold_s: float | None) -> Settings:
    overrides: dict[str, Any] = {"clock.speed_factor": speed, "rerun.mode": "off"}
    if hold_s is not None:
        overrides["scenario.duration_s"] = hold_s
    return settings_or_exit(console, config, overrides)


@reliability_app.command("matrix")
def matrix(
    out: Annotated[Path, typer.Option(help="results directory")] = Path("runs/chaos-matrix"),
    speed: Annotated[float, typer.Option(help="SITL speed factor")] = 2.0,
    hold: Annotated[float, typer.Option(help="hold at the low reference [s]")] = 20.0,
    seed: Annotated[int, typer.Option(help="seed of the flights and the proxy")] = 3,
    case: Annotated[
        list[str] | None, typer.Option(help="only cases whose name contains this (repeatable)")
    ] = None,
    config: Annotated[Path | None, typer.Option(help="configuration file")] = None,
) -> None:
    """Fly the chaos matrix; writes results.md / results.json (rewritten after each flight)."""
    from lab.reliability.cases import MATRIX
    from lab.reliability.matrix import run_matrix
    from lab.reliability.table import row

    chosen = [c for c in MATRIX if not case or any(k in c.name for k in case)]
    if not chosen:
        console.print(f"[red]no case matches {case}[/red]")
        raise typer.Exit(2)
    settings = _settings(config, speed, hold)
    records = run_matrix(
        settings, out, seed, chosen, progress=lambda r: console.print(" | ".join(row(r)))
    )
    console.print(f"wrote {out / 'results.md'}")
    if any(r["crashed"] or not r["landed_safely"] for r in records):
        raise typer.Exit(1)


@reliability_app.command("soak")
def soak_command(
    out: Annotated[Path, typer.Option(help="results directory")] = Path("runs/soak"),
    minutes: Annotated[float, typer.Option(help="simulated minutes of hold")] = 30.0,
    speed: Annotated[float, typer.Option(help="SITL speed factor")] = 2.0,
    seed: Annotated[int, typer.Option(help="seed")] = 3,
    every: Annotated[float, typer.Option(help="sampling period [wall s]")] = 10.0,
    config: Annotated[Path | None, typer.Option(help="configuration file")] = None,
) -> None:
    """A long hold with repeated fault episodes; writes soak.json (samples over time)."""
    from lab.reliability.soak import soak

    settings = _settings(config, speed, None)
    report = asyncio.run(soak(settings, out, seed, minutes * 60.0, every))
    console.print_json(json.dumps({k: report[k] for k in ("summary", "logs")}, default=str))


@reliability_app.command("links")
def links_command(
    out: Annotated[Path, typer.Option(help="results directory")] = Path("runs/links"),
    hold: Annotated[float, typer.Option(help="hold at the low reference [s]")] = 16.0,
    seed: Annotated[int, typer.Option(help="seed")] = 1,
    seeds: Annotated[int, typer.Option(help="fly seeds seed .. seed+seeds-1 on every link")] = 1,
    link: Annotated[
        list[str] | None, typer.Option(help="direct | router | serial (repeatable; default all)")
    ] = None,
    config: Annotated[Path | None, typer.Option(help="configuration file")] = None,
) -> None:
    """The same flight over UDP, through MAVProxy and over a 921600-baud line, in real time;
    writes results.md / results.json (docs/links.md)."""
    from lab.reliability.links import LINKS, markdown, run_links

    chosen = link or list(LINKS)
    unknown = sorted(set(chosen) - set(LINKS))
    if unknown:
        console.print(f"[red]unknown link(s) {unknown}; choose from {', '.join(LINKS)}[/red]")
        raise typer.Exit(2)
    overrides: dict[str, Any] = {
        "rerun.mode": "off",
        "scenario.duration_s": hold,
        "link.heartbeat_timeout_s": 30.0,
        "preflight.stream_hold_s": 0.0,  # the router is told --streamrate=-1
    }
    settings = settings_or_exit(console, config, overrides)
    records = run_links(settings, out, seed, chosen, seeds)
    console.print(markdown(records), markup=False, highlight=False)


def register(app: typer.Typer) -> None:
    app.add_typer(reliability_app, name="reliability")
