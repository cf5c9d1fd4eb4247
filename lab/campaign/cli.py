"""``gcs campaign SPEC.yaml``: a Monte Carlo campaign on a local process pool or on ray."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gcs.cli_console import make_console

console = make_console()


def campaign_command(
    spec: Annotated[Path, typer.Argument(help="campaign YAML (see lab.campaign.spec)")],
    executor: Annotated[
        str | None, typer.Option(help="local | ray | serial (default: the spec's, else local)")
    ] = None,
    address: Annotated[
        str | None, typer.Option(help="ray cluster address (default: start a local ray)")
    ] = None,
    workers: Annotated[int | None, typer.Option(min=1, help="worker processes / CPUs")] = None,
    out: Annotated[Path | None, typer.Option(help="results directory")] = None,
    progress: Annotated[bool, typer.Option(help="show the progress bar")] = True,
) -> None:
    """Run scenarios x controllers x seeds x grid; results stream to Parquet (a re-run resumes,
    skipping finished runs); summary.csv and plots are written beside the table."""
    from core.optional_extras import MissingExtraError
    from lab.campaign.executors import RunFailed
    from lab.campaign.overrides import OverrideError
    from lab.campaign.runner import run_campaign
    from lab.campaign.spec import CampaignSpecError, load_campaign
    from lab.campaign.summary import render, write_summary

    if executor is not None and executor not in ("local", "ray", "serial"):
        console.print("[red]--executor must be local, ray or serial[/red]")
        raise typer.Exit(2)
    try:
        campaign = load_campaign(spec)
        outcome = run_campaign(
            campaign, executor=executor, workers=workers, address=address, out_dir=out,
            console=console, show_progress=progress,
        )  # fmt: skip
    except (CampaignSpecError, OverrideError, ValueError, MissingExtraError) as err:
        console.print(str(err), style="red", markup=False, highlight=False)
        raise typer.Exit(2) from None
    except RunFailed as err:
        console.print(f"[red]{err}[/red] (finished runs are stored; re-run to resume)")
        raise typer.Exit(1) from None
    summary, files = write_summary(outcome.results, outcome.out_dir)
    console.print(render(summary, f"{campaign.name}: {len(outcome.results)} runs"))
    console.print(
        f"ran {outcome.n_ran}, found done {outcome.n_skipped}, {outcome.wall_s:.1f} s "
        f"({outcome.executor}); table {outcome.out_dir / 'results.parquet'}"
    )
    for f in files:
        console.print(f"wrote {f}")


def register(app: typer.Typer) -> None:
    """Add ``campaign`` to the ``gcs`` command line."""
    app.command("campaign")(campaign_command)
