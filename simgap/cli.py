"""``gcs diagnose``: the typer sub-command (registered on the main app)."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

console = Console()

AfterExport = Callable[[Any, Sequence[Any], dict[str, Any], int], None]
AFTER_EXPORT: list[AfterExport] = []
"""Run after ``--export`` with (report, test logs, fragment, seed): the tools above gcs and
sitl register the simulator re-run here (``lab.diagnose.cli``), so gcs never imports them."""


def diagnose_command(
    logs: Annotated[list[Path] | None, typer.Argument(help="flight logs, split by flight")] = None,
    train: Annotated[list[Path] | None, typer.Option("--train", help="logs to fit on")] = None,
    test: Annotated[list[Path] | None, typer.Option("--test", help="logs to judge on")] = None,
    reference: Annotated[
        list[Path] | None,
        typer.Option(
            "--reference",
            help="other flights of the same vehicle (e.g. away from the ground): used only to "
            "separate candidates the train and test logs cannot tell apart",
        ),
    ] = None,
    vehicle: Annotated[
        str | None, typer.Option(help="key=value,... e.g. mass_kg=0.5,rotor_radius_m=0.0762")
    ] = None,
    vehicle_file: Annotated[
        Path | None, typer.Option(help="vehicle YAML/JSON or config.yaml")
    ] = None,
    map_: Annotated[
        str | None, typer.Option("--map", help="contract=name,... e.g. truth_z=z")
    ] = None,
    names: Annotated[str | None, typer.Option(help="header for header-less files")] = None,
    angles: Annotated[str, typer.Option(help="unit of roll/pitch: rad|deg")] = "rad",
    z_down: Annotated[
        bool | None,
        typer.Option(
            "--z-down/--z-up",
            help="the logs are NED (z down) / z up; default: detected from az or the heights",
        ),
    ] = None,
    time_unit: Annotated[str, typer.Option(help="unit of t: s|ms|us")] = "s",
    out: Annotated[Path, typer.Option(help="report directory")] = Path("diagnosis"),
    json_: Annotated[Path | None, typer.Option("--json", help="write the JSON here too")] = None,
    rrd: Annotated[Path | None, typer.Option(help="also write a rerun recording (.rrd)")] = None,
    seed: Annotated[int, typer.Option(help="bootstrap seed")] = 0,
    export: Annotated[
        Path | None,
        typer.Option(
            help="write the found effects as a config.yaml fragment, then re-run the simulator "
            "on the test flights with and without it"
        ),
    ] = None,
) -> None:
    """Find where the simulator disagrees with the flight logs, which unmodelled effect
    explains it, and how much of the gap it closes on the test logs."""
    from simgap.logs import (
        LoadOptions,
        LogFormatError,
        MissingColumnsError,
        load_logs,
        parse_column_map,
        parse_names,
    )
    from simgap.pipeline import diagnose, split_by_flight, to_json
    from simgap.report import write_report
    from simgap.vehicle import parse_vehicle

    if angles not in ("rad", "deg") or time_unit not in ("s", "ms", "us"):
        console.print("[red]--angles must be rad|deg and --time-unit s|ms|us[/red]")
        raise typer.Exit(2)
    try:
        options = LoadOptions(
            column_map=parse_column_map(map_),
            names=parse_names(names),
            angles=angles,  # type: ignore[arg-type]
            z_down=z_down,
            time_unit=time_unit,  # type: ignore[arg-type]
        )
        veh = parse_vehicle(vehicle, vehicle_file)
        if train or test:
            if not (train and test):
                raise ValueError("give both --train and --test (or only positional logs)")
            if logs:
                raise ValueError("give either positional logs or --train/--test, not both")
            train_logs, test_logs = load_logs(train, options), load_logs(test, options)
        else:
            train_logs, test_logs = split_by_flight(load_logs(logs or [], options))
        refs = {"reference": load_logs(reference, options)} if reference else None
        report = diagnose(train_logs, test_logs, veh, seed, refs)
    except (ValueError, LogFormatError, MissingColumnsError) as err:
        console.print(f"[red]{err}[/red]", highlight=False)
        raise typer.Exit(2) from None
    md = write_report(report, out)
    if rrd is not None:
        from simgap.recording import write_recording

        console.print(f"recording: {write_recording(report, rrd)}")
    data = to_json(report)
    if json_ is not None:
        json_.write_text(json.dumps(data, indent=2), encoding="utf-8")
    for name, chosen in data["columns_from"].items():
        console.print(f"{name}: truth from {chosen.get('truth', '-')}", highlight=False)
        for column, src in chosen.items():
            if column != "truth":
                console.print(f"  {column} <- {src}", highlight=False)
    v = data["verdict"]
    w = data["where"]
    console.print(
        f"verdict: [bold]{v['family']}[/bold] ({v['effect']}) on {v['channel'] or '-'}: "
        f"{v['status']}, closure {100 * v['closure_test']:.0f} %"
    )
    for b in data["effect_bands"]:
        console.print(f"  effect band of {b['effect']}: z/R {b['z_over_R_band'] or '-'}")
    for why in v["reasons"]:
        console.print(f"  why: {why}", highlight=False)
    console.print(
        f"where: {w['channel'] or '-'}, z/R band {w['z_over_R_band'] or '-'}"
        f"{' (at hold)' if w['band_at_hold'] else ''}, "
        f"{len(w['windows'])} window(s)"
    )
    table = Table("effect", "family", "channel", "weight", "closure")
    for r in data["ranking"][:8]:
        table.add_row(
            r["effect"],
            r["family"],
            r["channel"],
            f"{r['weight']:.3f}",
            f"{100 * r['closure_test']:.0f} %",
        )
    console.print(table)
    console.print(f"report: {md}")
    if export is not None:
        from simgap.export import write_fragment

        frag, skipped = write_fragment(report.diagnosis.verdict, export)
        console.print(f"config fragment: {export} ({', '.join(frag) or 'nothing to export'})")
        for k, why in skipped.items():
            console.print(f"  not exported: {k}: {why}", highlight=False)
        for hook in AFTER_EXPORT:
            hook(report, test_logs, frag, seed)


def register(app: typer.Typer) -> None:
    """Add ``diagnose`` to the ``gcs`` command line."""
    app.command("diagnose")(diagnose_command)
