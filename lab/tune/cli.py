"""``gcs tune SPEC.yaml``: simulation-based optimisation of controller parameters."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from gcs.cli_console import make_console

console = make_console()


def tune_command(
    spec: Annotated[Path, typer.Argument(help="tuning YAML (see lab.tune.spec)")],
    executor: Annotated[
        str | None, typer.Option(help="local | ray | serial (default: the spec's)")
    ] = None,
    address: Annotated[str | None, typer.Option(help="ray cluster address")] = None,
    workers: Annotated[int | None, typer.Option(min=1, help="worker processes / CPUs")] = None,
    json_file: Annotated[Path | None, typer.Option("--json", help="write the result here")] = None,
) -> None:
    """Tune controller parameters by simulation (thesis ch. 4): Polak-Ribiere CG with a
    finite-difference gradient (4.7) evaluated in parallel, the adjoint gradient (4.5)-(4.6)
    on the reduced model, or scipy BFGS / L-BFGS-B."""
    from core.optional_extras import MissingExtraError
    from lab.campaign.executors import RunFailed
    from lab.tune.report import render
    from lab.tune.run import run_tuning
    from lab.tune.spec import TuneSpecError, load_tuning

    if executor is not None and executor not in ("local", "ray", "serial"):
        console.print("[red]--executor must be local, ray or serial[/red]")
        raise typer.Exit(2)
    try:
        tuning = load_tuning(spec)
        record = run_tuning(tuning, executor=executor, workers=workers, address=address)
    except (TuneSpecError, ValueError, MissingExtraError) as err:
        console.print(str(err), style="red", markup=False, highlight=False)
        raise typer.Exit(2) from None
    except RunFailed as err:
        console.print(str(err), style="red", markup=False, highlight=False)
        raise typer.Exit(1) from None
    for table in render(record):
        console.print(table)
    if json_file is not None:
        json_file.write_text(json.dumps(record, indent=2, allow_nan=True) + "\n", encoding="utf-8")
        console.print(f"wrote {json_file}")


def register(app: typer.Typer) -> None:
    """Add ``tune`` to the ``gcs`` command line."""
    app.command("tune")(tune_command)
