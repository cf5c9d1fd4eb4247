"""Rich tables of a tuning record (see ``lab.tune.run``)."""

from __future__ import annotations

import math
from typing import Any

from rich.markup import escape
from rich.table import Table


def _f(x: Any, spec: str = ".4f") -> str:
    if x is None:
        return "—"
    if isinstance(x, float):
        return "—" if not math.isfinite(x) else format(x, spec)
    return str(x)


def _label(run: dict[str, Any]) -> str:
    return f"{run['method']} ({run['gradient']})"


def values_table(record: dict[str, Any]) -> Table:
    """Tuned values and cost of every run (with the thesis's Table 4.3 when it applies)."""
    runs = record["runs"]
    thesis = record.get("thesis_table_4_3", {})
    table = Table(title=f"{record['name']}: {record['problem']}, {record['executor']} "
                        f"x{record['workers']}, {record['wall_s']:.1f} s")  # fmt: skip
    table.add_column("parameter")
    for run in runs:
        table.add_column(_label(run), justify="right")
    for key in thesis:
        table.add_column(f"thesis {key}", justify="right", style="dim")
    for name in runs[0]["values"]:
        table.add_row(
            name,
            *(_f(r["values"][name]) for r in runs),
            *(_f(t["gains"][name]) for t in thesis.values()),
        )
    table.add_section()
    cost = escape("train RMSE [m]") if record["problem"] == "scenario" else "J(u*)"
    table.add_row(cost, *(_f(r["J"]) for r in runs), *(_f(t["J_thesis"]) for t in thesis.values()))
    if thesis:
        table.add_row(
            "J of thesis gains here", *([""] * len(runs)),
            *(_f(t["J_of_thesis_gains_here"], ".5f") for t in thesis.values()),
        )  # fmt: skip
        for key, t in thesis.items():
            table.add_row(
                f"iter. to J <= {t['J_thesis']}",
                *(_f(r["first_iteration_below"][key]) for r in runs),
                *([""] * len(thesis)),
            )
    table.add_row("iterations", *(str(r["iterations"]) for r in runs), *([""] * len(thesis)))
    table.add_row(
        "cost evaluations", *(str(r["cost_evaluations"]) for r in runs), *([""] * len(thesis))
    )
    table.add_row(escape("wall [s]"), *(f"{r['wall_s']:.1f}" for r in runs), *([""] * len(thesis)))
    return table


def heldout_table(record: dict[str, Any]) -> Table:
    """Held-out-seed RMSE before and after tuning (scenario problems)."""
    n = len(record["test_seeds"])
    table = Table(title=f"{record['scenario']} / {record['controller']}: RMSE on {n} held-out "
                        f"seeds (trained on {len(record['train_seeds'])})")  # fmt: skip
    for col in ("", escape("RMSE [m] mean ± sd"), "seeds improved"):
        table.add_column(col, justify="right")
    b = record["test_rmse_before"]
    table.add_row("before (initial values)", f"{b['mean']:.4f} ± {b['sd']:.4f}", "")
    for r in record["runs"]:
        a = r["test_rmse_after"]
        table.add_row(f"after {_label(r)}", f"{a['mean']:.4f} ± {a['sd']:.4f}",
                      f"{r['test_seeds_improved']}/{n}")  # fmt: skip
    if "test_rmse_baseline" in record:
        c = record["test_rmse_baseline"]
        table.add_row(f"baseline {record['baseline']}", f"{c['mean']:.4f} ± {c['sd']:.4f}", "")
    return table


def render(record: dict[str, Any]) -> list[Table]:
    tables = [values_table(record)]
    if record["problem"] == "scenario":
        tables.append(heldout_table(record))
    return tables
