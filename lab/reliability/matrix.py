"""Fly every case of the chaos matrix (one after the other) and write the results table."""

from __future__ import annotations

import asyncio
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from core.settings import Settings
from lab.reliability import table
from lab.reliability.cases import MATRIX
from lab.reliability.flight import ChaosCase, fly_case


def slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")[:60]


def run_matrix(
    settings: Settings,
    out_dir: Path,
    seed: int,
    cases: Sequence[ChaosCase] = MATRIX,
    controller: str = "ftc1",
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Fly ``cases``; the table is rewritten after every flight (a long run can be watched)."""
    records: list[dict[str, Any]] = []
    for i, case in enumerate(cases):
        run_dir = out_dir / f"{i:02d}-{slug(case.name)}"
        record = asyncio.run(fly_case(settings, case, seed, run_dir, controller)).as_dict()
        records.append(record)
        table.write(records, out_dir)
        if progress is not None:
            progress(record)
    return records
