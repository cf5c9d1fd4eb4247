"""``gcs sim ...``: in-process lock-step simulations of the thesis's scenarios (no network)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Annotated, Any

import typer

from core.settings import ConfigError
from gcs.cli_console import make_console, settings_or_exit
from gcs.scenarios import Scenario, from_settings, hover_ge, with_settings

sim_app = typer.Typer(no_args_is_help=True, help="In-process lock-step simulations (no network).")
console = make_console()

SeedsOption = Annotated[int, typer.Option(min=1, help="run seeds 0..N-1")]
JsonOption = Annotated[Path | None, typer.Option("--json", help="write the results here")]
ControllersOption = Annotated[
    str | None, typer.Option(help="comma-separated rows (default: all of the scenario's)")
]
LogDirOption = Annotated[Path | None, typer.Option(help="write every run's flight log CSV")]
ConfigOption = Annotated[
    Path | None,
    typer.Option(help="configuration file (default: the embedded one); see from_settings"),
]


def _rows(spec: Scenario, controllers: str | None) -> list[str]:
    """The rows to run: the baseline first, then the asked ones (all by default)."""
    names = list(spec.controllers) if controllers is None else [
        c.strip() for c in controllers.split(",") if c.strip()
    ]  # fmt: skip
    unknown = [n for n in names if n not in spec.controllers]
    if unknown:
        raise ValueError(
            f"unknown controller(s) {unknown} for {spec.name}; choose from {list(spec.controllers)}"
        )
    return [spec.baseline] + [n for n in names if n != spec.baseline]


def _section(
    spec: Scenario, rows: list[str], n_seeds: int, title: str, log_dir: Path | None
) -> dict[str, Any]:
    from lab.sim.report import render_table, run_campaign, summarize, thesis_record  # heavy

    seeds = list(range(n_seeds))
    results = run_campaign(spec, rows, seeds)
    summary = summarize(results, spec)
    console.print(render_table(summary, spec, title, n_seeds))
    if log_dir is not None:
        log_dir.mkdir(parents=True, exist_ok=True)
        for runs in results.values():
            for r in runs:
                r.write_flight_log(
                    log_dir / f"{spec.name.replace('/', '_')}_{r.controller}_{r.seed}.csv"
                )
    return {
        "scenario": spec.name,
        "fault": spec.fault,
        "seeds": seeds,
        "controllers": summary,
        "thesis": thesis_record(spec),
        "statistics_definition": (
            f"height error e = z_ref - truth_z over outer-loop samples with t >= "
            f"{spec.rmse_from_s:g} s (rmse_full: whole run); mean over seeds"
        ),
    }


def _finish(record: dict[str, Any], json_file: Path | None) -> None:
    if json_file is not None:
        json_file.write_text(json.dumps(record, indent=2, allow_nan=True) + "\n", encoding="utf-8")
        console.print(f"wrote {json_file}")


def _fail(err: Exception) -> typer.Exit:
    console.print(f"[red]{err}[/red]", highlight=False)
    return typer.Exit(2)


@sim_app.command("hover-ge")
def hover_ge_command(
    seeds: SeedsOption = 1,
    json_file: JsonOption = None,
    fault: Annotated[str, typer.Option(help="scheduled (thesis) or stochastic_ge")] = "scheduled",
    stochastic_seeds: Annotated[
        int, typer.Option(min=0, help="also run stochastic_ge over this many seeds (0: skip)")
    ] = 20,
    controllers: ControllersOption = None,
    rmse_from_s: Annotated[float, typer.Option(help="start of the RMSE window [s]")] = 5.0,
    log_dir: LogDirOption = None,
    config: ConfigOption = None,
) -> None:
    """Thesis Table 5.4 (5.2.3): RMSE of PD / FTC 1 / FTC 2 next to the thesis's."""
    settings = settings_or_exit(console, config)
    try:
        base = with_settings(hover_ge(fault), settings)
        spec = dataclasses.replace(base, rmse_from_s=rmse_from_s)
        rows = _rows(spec, controllers)
        record = _section(
            spec, rows, seeds,
            f"hover-ge, {fault} faults, {seeds} seed(s), RMSE from {rmse_from_s:g} s", log_dir,
        )  # fmt: skip
        if stochastic_seeds and fault != "stochastic_ge":
            stoch = dataclasses.replace(
                with_settings(hover_ge("stochastic_ge"), settings), rmse_from_s=rmse_from_s
            )
            record["stochastic"] = _section(
                stoch, rows, stochastic_seeds,
                f"hover-ge, stochastic_ge faults, {stochastic_seeds} seeds", log_dir,
            )  # fmt: skip
    except (KeyError, ValueError) as err:
        raise _fail(err) from None
    _finish(record, json_file)


@sim_app.command("table-5-4")
def table_5_4_command(
    seeds: SeedsOption = 20,
    json_file: JsonOption = None,
    reading: Annotated[
        list[str] | None, typer.Option(help="only this reading (repeatable; default: all)")
    ] = None,
) -> None:
    """Thesis Table 5.4 under every reading of its open choices (lab.sim.table_5_4)."""
    from lab.sim.table_5_4 import READINGS, interpretation_table, render_interpretations

    unknown = sorted(set(reading or ()) - set(READINGS))
    if unknown:
        raise _fail(ValueError(f"unknown reading(s) {unknown}; choose from {list(READINGS)}"))
    rows = interpretation_table(hover_ge(), list(range(seeds)), reading)
    console.print(render_interpretations(rows, seeds))
    _finish({"seeds": list(range(seeds)), "readings": rows}, json_file)


@sim_app.command("multi-controller")
def multi_controller_command(
    seeds: SeedsOption = 5,
    json_file: JsonOption = None,
    log_dir: LogDirOption = None,
    config: ConfigOption = None,
) -> None:
    """Thesis Table 5.3 (5.1.3): classical PD vs the multi-controller on MoCap feedback."""
    spec = from_settings(settings_or_exit(console, config), "multi-controller")
    record = _section(
        spec, _rows(spec, None), seeds,
        f"multi-controller, {seeds} seed(s), statistics from {spec.rmse_from_s:g} s", log_dir,
    )  # fmt: skip
    _finish(record, json_file)


@sim_app.command("bebop-hover")
def bebop_hover_command(
    seeds: SeedsOption = 5,
    json_file: JsonOption = None,
    config: ConfigOption = None,
    controllers: ControllersOption = None,
    log_dir: LogDirOption = None,
    vehicle: Annotated[
        str,
        typer.Option(help="reduced_z, or rigid_body: the 6-DOF SITL vehicle flying gcs fly's plan"),
    ] = "reduced_z",
    hold_s: Annotated[
        float | None, typer.Option(help="rigid_body: hold at the low reference [s]")
    ] = None,
    rmse_after_step_s: Annotated[
        float | None, typer.Option(help="rigid_body: RMSE from this long after the step [s]")
    ] = None,
) -> None:
    """Thesis Table 5.5 settings (5.2.3) in-process: PD / FTC 1 / FTC 2 on vision feedback
    (thesis rows) and the product rows pd_kf / ftc1_kf (kalman detector)."""
    try:
        spec = from_settings(settings_or_exit(console, config), "bebop-hover")
        if vehicle == "rigid_body":
            from lab.sim.rigid_twin import fly_twin  # the fly mission's modules: only here

            spec = fly_twin(spec, hold_s, rmse_after_step_s)
        elif vehicle != "reduced_z" or hold_s is not None or rmse_after_step_s is not None:
            raise ValueError(
                "--vehicle must be reduced_z or rigid_body; --hold-s and --rmse-after-step-s "
                "need --vehicle rigid_body"
            )
        record = _section(
            spec, _rows(spec, controllers), seeds,
            f"{spec.name}, {seeds} seed(s), RMSE from {spec.rmse_from_s:g} s", log_dir,
        )  # fmt: skip
    except (ConfigError, KeyError, ValueError) as err:
        raise _fail(err) from None
    _finish(record, json_file)
