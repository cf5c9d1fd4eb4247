"""``gcs sim ...``: in-process lock-step simulations (no network, no wall clock)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console

from gcs.sim.report import render_table, run_campaign, summarize, thesis_record
from gcs.sim.scenarios import ScenarioSpec, hover_ge

sim_app = typer.Typer(no_args_is_help=True, help="In-process lock-step simulations (no network).")
console = Console()


def _section(spec: ScenarioSpec, controllers: list[str], seeds: list[int], title: str,
             log_dir: Path | None) -> dict[str, Any]:  # fmt: skip
    results = run_campaign(spec, controllers, seeds)
    summary = summarize(results)
    console.print(render_table(summary, title, len(seeds)))
    if log_dir is not None:
        log_dir.mkdir(parents=True, exist_ok=True)
        for runs in results.values():
            for r in runs:
                r.write_flight_log(
                    log_dir / f"{spec.name.replace('/', '_')}_{r.controller}_{r.seed}.csv"
                )
    return {"scenario": spec.name, "fault": spec.fault, "seeds": seeds, "controllers": summary}


@sim_app.command("hover-ge")
def hover_ge_command(
    seeds: Annotated[int, typer.Option(min=1, help="seeds 0..N-1 of the main table")] = 1,
    json_file: Annotated[Path | None, typer.Option("--json", help="write the results here")] = None,
    fault: Annotated[str, typer.Option(help="scheduled (thesis) or stochastic_ge")] = "scheduled",
    stochastic_seeds: Annotated[
        int, typer.Option(min=0, help="also run stochastic_ge over this many seeds (0: skip)")
    ] = 20,
    controllers: Annotated[str, typer.Option(help="comma-separated")] = "pd,ftc1,ftc2,multi",
    rmse_from_s: Annotated[float, typer.Option(help="start of the RMSE window [s]")] = 5.0,
    log_dir: Annotated[Path | None, typer.Option(help="write every run's flight log CSV")] = None,
) -> None:
    """Thesis Table 5.4 (section 5.2.3): RMSE of PD / FTC 1 / FTC 2 next to the thesis's."""
    names = [c.strip() for c in controllers.split(",") if c.strip()]
    if "pd" not in names:
        names.insert(0, "pd")
    try:
        spec = dataclasses.replace(hover_ge(fault), rmse_from_s=rmse_from_s)
        record: dict[str, Any] = _section(
            spec, names, list(range(seeds)),
            f"hover-ge, {fault} faults, {seeds} seed(s), RMSE from {rmse_from_s:g} s", log_dir,
        )  # fmt: skip
        if stochastic_seeds and fault != "stochastic_ge":
            stoch = dataclasses.replace(hover_ge("stochastic_ge"), rmse_from_s=rmse_from_s)
            record["stochastic"] = _section(
                stoch, names, list(range(stochastic_seeds)),
                f"hover-ge, stochastic_ge faults, {stochastic_seeds} seeds", log_dir,
            )  # fmt: skip
    except (KeyError, ValueError) as err:
        console.print(f"[red]{err}[/red]", highlight=False)
        raise typer.Exit(2) from None
    record["thesis"] = thesis_record()
    record["rmse_definition"] = (
        f"RMSE of z_ref - truth_z over outer-loop samples (0.05 s) with t >= {rmse_from_s:g} s; "
        "rmse_full over the whole run"
    )
    if json_file is not None:
        json_file.write_text(json.dumps(record, indent=2, allow_nan=True) + "\n", encoding="utf-8")
        console.print(f"wrote {json_file}")
