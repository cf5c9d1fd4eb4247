"""``gcs gap-bench`` and the simulator re-run after ``gcs diagnose --export``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.table import Table

if TYPE_CHECKING:
    from lab.diagnose.generators.cases import GeneratorResult

console = Console()


def gap_bench_command(
    cases: Annotated[int, typer.Option(help="number of blind cases")] = 24,
    seed: Annotated[int, typer.Option(help="case seed")] = 0,
    json_: Annotated[Path | None, typer.Option("--json", help="write the results here")] = None,
    kinds: Annotated[
        str | None, typer.Option(help="only these case kinds, comma separated (e.g. none)")
    ] = None,
    first: Annotated[int, typer.Option(help="start at this case (run ranges in parallel)")] = 0,
    generator: Annotated[
        str,
        typer.Option(
            help="project (its own simulator), rotorpy, or ardupilot-sitl (the firmware's own "
            "physics; needs GEBRIDGE_ARDUCOPTER): independent generators are scored apart"
        ),
    ] = "project",
    logs: Annotated[
        Path | None,
        typer.Option(
            help="independent generators: keep each case's flown logs here and read them back "
            "on the next run of the same case (diagnoser changes re-scored without re-flying)"
        ),
    ] = None,
) -> None:
    """Blind benchmark: pseudo-real logs with hidden effects, diagnosed without knowing them."""
    if generator != "project":
        _generator_bench(generator, cases, seed, kinds, first, json_, logs)
        return
    from lab.diagnose.gapbench import confusion, run_bench, summary_json

    def progress(r) -> None:  # type: ignore[no-untyped-def]
        console.print(
            f"case {r.case.index:3d} {r.case.kind:26s} {r.case.airframe.name:12s} -> "
            f"{r.verdict.family:24s} {r.verdict.status:11s} "
            f"closure {100 * r.verdict.closure_test:4.0f} %"
            f"  {'ok' if r.correct else 'MISS'}"
            f"{'' if r.found_all else ' (not all found)'}",
            highlight=False,
        )
        x = r.rerun
        console.print(
            f"         re-run: height RMSE {1000 * x.rmse_before_m:.1f} -> "
            f"{1000 * x.rmse_after_m:.1f} mm, tracking-error W {1000 * x.w_before_m:.1f} -> "
            f"{1000 * x.w_after_m:.1f} mm",
            highlight=False,
        )

    from lab.diagnose.gapbench import KIND_ORDER

    selected = tuple(k.strip() for k in kinds.split(",")) if kinds else KIND_ORDER
    try:
        summary = run_bench(cases, seed, progress, selected, first)
    except ValueError as err:
        console.print(f"[red]{err}[/red]", highlight=False)
        raise typer.Exit(2) from None
    wide = Console(width=max(console.width, 200))
    rows, cols, m = confusion(summary.results)
    table = Table("true \\ verdict", *cols, title="confusion matrix")
    for label, counts in zip(rows, m, strict=True):
        table.add_row(label, *(str(c) if c else "." for c in counts))
    wide.print(table)
    metrics = Table("metric", "value", "target")
    targets = {
        "top1_accuracy_single": ">= 0.90",
        "false_alarm_rate_clean": "<= 0.05",
        "mean_closure_in_library": ">= 0.80",
        "outside_unexplained_or_partial": ">= 0.80",
        "double_found_both": ">= 0.80",
        "stochastic_recognised": ">= 0.80",
        "diagnose_seconds_per_10min_log": "< 60",
    }
    for k, v in summary.metrics.items():
        metrics.add_row(
            k,
            "-" if v is None else (f"{v:.3f}" if isinstance(v, float) else str(v)),
            targets.get(k, ""),
        )
    wide.print(metrics)
    if json_ is not None:
        json_.write_text(json.dumps(summary_json(summary), indent=2), encoding="utf-8")


def _generator_bench(
    generator: str,
    n: int,
    seed: int,
    kinds: str | None,
    first: int,
    json_: Path | None,
    logs: Path | None = None,
) -> None:
    """gap-bench on an independent generator's logs (lab.diagnose.generators)."""
    from lab.diagnose.generators import ardupilot_sitl_cases, rotorpy_cases
    from lab.diagnose.generators.cases import metrics, nominal, run_cases

    modules = {"rotorpy": rotorpy_cases, "ardupilot-sitl": ardupilot_sitl_cases}
    if generator not in modules:
        console.print(f"[red]--generator must be project, {', '.join(modules)}[/red]")
        raise typer.Exit(2)
    module = modules[generator]
    try:
        selected = tuple(k.strip() for k in kinds.split(",")) if kinds else module.KINDS
        todo = module.cases(n, seed, selected)[first:]
        vehicle = nominal(generator, module.nominal_vehicle, logs)
    except (ValueError, RuntimeError) as err:
        console.print(f"[red]{err}[/red]", highlight=False)
        raise typer.Exit(2) from None

    done: list[GeneratorResult] = []

    def progress(r) -> None:  # type: ignore[no-untyped-def]
        console.print(
            f"{generator} case {r.case.index:3d} {r.case.kind:44s} -> {r.verdict.family:26s} "
            f"{r.verdict.status:11s} closure {100 * r.verdict.closure_test:4.0f} %  "
            f"{'ok' if r.correct else 'MISS'}{'' if r.found_all else ' (not all found)'}",
            highlight=False,
        )
        done.append(r)
        if json_ is not None:  # after every case: a long run interrupted keeps its cases
            _write_generator_json(json_, generator, seed, done)

    results = run_cases(todo, module.fly_case, vehicle, progress, logs)
    table = Table("metric", "value", "target", title=f"gap-bench on {generator}")
    targets = {"top1_accuracy_single": ">= 0.80", "pairs_found_both": ">= 0.80",
               "stochastic_recognised": ">= 0.80", "false_alarm_rate_clean": "<= 0.05"}  # fmt: skip
    for k, v in metrics(results).items():
        table.add_row(k, "-" if v is None else (f"{v:.3f}" if isinstance(v, float) else str(v)),
                      targets.get(k, ""))  # fmt: skip
    console.print(table)


def _write_generator_json(
    path: Path, generator: str, seed: int, results: list[GeneratorResult]
) -> None:
    from lab.diagnose.generators.cases import metrics, result_json

    data = {"generator": generator, "seed": seed, "metrics": metrics(results),
            "cases": [result_json(r) for r in results]}  # fmt: skip
    path.write_text(json.dumps(data, indent=2), encoding="utf-8")


def print_rerun(report, test_logs, frag, seed: int) -> None:  # type: ignore[no-untyped-def]
    """After ``gcs diagnose --export``: replay the test flights in the simulator with and
    without the exported fragment and print the trajectory gap per z/R band."""
    from lab.diagnose.rerun import rerun

    try:
        result = rerun(test_logs, report.vehicle, frag, seed)
    except ValueError as err:
        console.print(f"[yellow]no simulator re-run: {err}[/yellow]", highlight=False)
        return
    table = Table(
        "z/R",
        "n",
        "height RMSE before",
        "after",
        "tracking-error W before",
        "after",
        title="simulator re-run of the test flights (sim vs real) [mm]",
    )
    for b in result.bands:
        table.add_row(
            f"{b.lo:g}..{b.hi:g}", str(b.n), f"{1000 * b.rmse_before_m:.1f}",
            f"{1000 * b.rmse_after_m:.1f}", f"{1000 * b.w_before_m:.1f}",
            f"{1000 * b.w_after_m:.1f}",
        )  # fmt: skip
    table.add_row(
        "all", "", f"{1000 * result.rmse_before_m:.1f}", f"{1000 * result.rmse_after_m:.1f}",
        f"{1000 * result.w_before_m:.1f}", f"{1000 * result.w_after_m:.1f}",
    )  # fmt: skip
    console.print(table)
    console.print(
        f"re-run closure: height RMSE {100 * result.closure_rmse:.0f} %, tracking-error "
        f"distribution {100 * result.closure_w:.0f} %"
    )


def register(app: typer.Typer) -> None:
    """Add ``gap-bench`` to the ``gcs`` command line, and the simulator re-run to
    ``gcs diagnose --export``."""
    from simgap.cli import AFTER_EXPORT

    app.command("gap-bench")(gap_bench_command)
    if print_rerun not in AFTER_EXPORT:
        AFTER_EXPORT.append(print_rerun)
