"""``gcs convert TLOG``: any MAVLink .tlog into the flight-log CSV of the contract."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from core.flightlog.contract import FLIGHT_LOG_COLUMNS, LogFormatError

console = Console(soft_wrap=True)


def tlog_to_csv(tlog: Path, out: Path) -> list[str]:
    """Convert ``tlog`` to ``out``; returns the columns written (contract order)."""
    from core.flightlog.importers import import_tlog  # pandas, pymavlink: only when converting

    frame = import_tlog(tlog)
    columns = [c for c in FLIGHT_LOG_COLUMNS if c in frame.columns]
    out.parent.mkdir(parents=True, exist_ok=True)
    frame[columns].to_csv(out, index=False)
    return columns


def convert(
    tlog: Annotated[Path, typer.Argument(help="MAVLink .tlog (gcs fly, MAVProxy, QGroundControl)")],
    output: Annotated[Path | None, typer.Option("-o", "--output", help="CSV path")] = None,
) -> None:
    """Turn a .tlog into the flight-log CSV (columns of the design's contract)."""
    out = output or tlog.with_suffix(".csv")
    if not tlog.is_file():
        console.print(f"[red]{tlog}: no such file[/red]")
        raise typer.Exit(2)
    try:
        columns = tlog_to_csv(tlog, out)
    except LogFormatError as err:
        console.print(f"[red]{err}[/red]", highlight=False)
        raise typer.Exit(2) from None
    console.print(f"wrote {out}: {', '.join(columns)}")
