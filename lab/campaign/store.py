"""Results that survive a crash of the driver: one Parquet part file per completed run,
written to a temporary name and renamed into place (atomic on POSIX), named by the run key.
A re-run lists the part files and skips those runs; ``merge`` gathers the parts of the current
campaign into ``results.parquet`` (deduplicated by run key, in task order)."""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

PART_SUFFIX = ".parquet"


class ResultStore:
    """Part files under ``<out>/parts``; the merged table is ``<out>/results.parquet``."""

    def __init__(self, out_dir: str | Path) -> None:
        self.out_dir = Path(out_dir)
        self.parts_dir = self.out_dir / "parts"
        self.parts_dir.mkdir(parents=True, exist_ok=True)
        self.results_path = self.out_dir / "results.parquet"

    def done_keys(self) -> set[str]:
        """Run keys that have a complete part file."""
        return {p.name[: -len(PART_SUFFIX)] for p in self.parts_dir.glob(f"*{PART_SUFFIX}")}

    def write(self, row: dict[str, Any]) -> Path:
        """Persist one run's row atomically as ``parts/<run_key>.parquet``."""
        key = row["run_key"]
        final = self.parts_dir / f"{key}{PART_SUFFIX}"
        tmp = self.parts_dir / f".{key}.{os.getpid()}.tmp"
        pq.write_table(pa.Table.from_pylist([row]), tmp)
        os.replace(tmp, final)
        return final

    def merge(self, keys: Sequence[str]) -> pd.DataFrame:
        """The rows of ``keys`` that are done, in that order, written to results.parquet."""
        order = {k: i for i, k in enumerate(dict.fromkeys(keys))}
        frames = [
            pd.read_parquet(self.parts_dir / f"{k}{PART_SUFFIX}") for k in self._present(order)
        ]
        if not frames:
            df = pd.DataFrame({"run_key": pd.Series(dtype=str)})
        else:
            df = pd.concat(frames, ignore_index=True)
            df = df.drop_duplicates("run_key", keep="last")
            df = df.sort_values("run_key", key=lambda s: s.map(order)).reset_index(drop=True)
        tmp = self.results_path.with_suffix(".tmp")
        df.to_parquet(tmp, index=False)
        os.replace(tmp, self.results_path)
        return df

    def _present(self, keys: Iterable[str]) -> list[str]:
        done = self.done_keys()
        return [k for k in keys if k in done]
