"""What a .rrd recording holds, read back with rerun's own reader (for tests and checks)."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from rerun.chunk import RrdReader


def entity_archetypes(rrd_path: Path | str) -> dict[str, set[str]]:
    """Entity path -> the archetypes logged to it (short names, e.g. ``"Pinhole"``)."""
    schema = RrdReader(rrd_path).stream().collect().schema()
    found: dict[str, set[str]] = defaultdict(set)
    for column in schema.component_columns():
        if column.archetype:
            found[column.entity_path].add(column.archetype.rsplit(".", 1)[-1])
    return dict(found)
