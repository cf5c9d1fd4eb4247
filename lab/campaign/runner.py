"""Drive a campaign: expand it, skip the runs already stored, run the rest on an executor while
a rich progress bar shows the ETA, store every finished run at once, merge the table."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import yaml
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from lab.campaign.executors import make_executor
from lab.campaign.expand import expand
from lab.campaign.spec import CampaignSpec
from lab.campaign.store import ResultStore
from lab.campaign.worker import execute


@dataclass(frozen=True)
class CampaignOutcome:
    """The merged table, how many runs ran now and how many were found done, where it is."""

    results: pd.DataFrame
    n_ran: int
    n_skipped: int
    out_dir: Path
    wall_s: float
    executor: str
    workers: int


def progress_bar(console: Console, show: bool = True) -> Progress:
    """Description, bar, done/total, elapsed and ETA."""
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("elapsed"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        console=console,
        disable=not show,
    )


def run_campaign(
    campaign: CampaignSpec,
    *,
    executor: str | None = None,
    workers: int | None = None,
    address: str | None = None,
    out_dir: str | Path | None = None,
    console: Console | None = None,
    show_progress: bool = True,
) -> CampaignOutcome:
    """Run every not-yet-stored run of ``campaign``; arguments override the spec's."""
    tasks = expand(campaign)
    out = Path(out_dir) if out_dir is not None else campaign.out_dir()
    store = ResultStore(out)
    (out / "campaign.yaml").write_text(
        yaml.safe_dump(campaign.model_dump(mode="json"), sort_keys=False), encoding="utf-8"
    )
    done = store.done_keys()
    todo = [t for t in tasks if t.key not in done]
    name = executor or campaign.executor
    n_workers = workers or campaign.workers
    t0 = time.perf_counter()
    console = console or Console()
    if todo:
        with (
            make_executor(name, n_workers, address or campaign.address) as ex,
            progress_bar(console, show_progress) as bar,
        ):
            n_workers = ex.workers
            job = bar.add_task(
                f"{campaign.name} ({ex.name} x{ex.workers})",
                total=len(tasks),
                completed=len(tasks) - len(todo),
            )
            for _, row in ex.imap_unordered(execute, todo):
                store.write(row)
                bar.advance(job)
    results = store.merge([t.key for t in tasks])
    return CampaignOutcome(
        results=results,
        n_ran=len(todo),
        n_skipped=len(tasks) - len(todo),
        out_dir=out,
        wall_s=time.perf_counter() - t0,
        executor=name,
        workers=n_workers or 0,
    )
