"""``gcs gap-bench``: the typer sub-command (registered on the main app)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

console = Console()


def gap_bench_command(
    cases: Annotated[int, typer.Option(help="number of blind cases")] = 24,
    seed: Annotated[int, typer.Option(help="case seed")] = 0,
    json_: Annotated[Path | None, typer.Option("--json", help="write the results here")] = None,
    kinds: Annotated[
        str | None, typer.Option(help="only these case kinds, comma separated (e.g. none)")
    ] = None,
) -> None:
    """Blind benchmark: pseudo-real logs with hidden effects, diagnosed without knowing them."""
    from lab.diagnose.gapbench import confusion, run_bench, summary_json

    def progress(r) -> None:  # type: ignore[no-untyped-def]
        console.print(
            f"case {r.case.index:3d} {r.case.kind:26s} {r.case.airframe.name:12s} -> "
            f"{r.verdict.family:24s} {r.verdict.status:11s} "
            f"closure {100 * r.verdict.closure_test:4.0f} %"
            f"  {'ok' if r.correct else 'MISS'}",
            highlight=False,
        )

    from lab.diagnose.gapbench import KIND_ORDER

    selected = tuple(k.strip() for k in kinds.split(",")) if kinds else KIND_ORDER
    try:
        summary = run_bench(cases, seed, progress, selected)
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


def register(app: typer.Typer) -> None:
    """Add ``gap-bench`` to the ``gcs`` command line."""
    app.command("gap-bench")(gap_bench_command)
