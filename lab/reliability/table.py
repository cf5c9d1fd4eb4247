"""The results table of chaos flights: Markdown (for docs/reliability.md) and JSON."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

COLUMNS = (
    "case",
    "RMSE [m]",
    "frames lost / sent",
    "setpoint gaps > 3 periods (max [s])",
    "GCS guard",
    "SITL failsafe",
    "reaction GCS / SITL [s]",
    "resumed",
    "mission",
    "crash",
    "landed safely (touchdown)",
)


def _num(value: float | None, spec: str = ".3f") -> str:
    return "n/a" if value is None else format(value, spec)


def _guard(actions: list[str]) -> str:
    holds = sum(a.startswith("safety guard holds") for a in actions)
    resumes = sum(a.startswith("safety guard resumes") for a in actions)
    lands = any(a.startswith("safety guard lands") for a in actions)
    parts = [f"hold x{holds}"] if holds else []
    parts += [f"resume x{resumes}"] if resumes else []
    parts += ["land"] if lands else []
    return ", ".join(parts) or "-"


def _sitl(failsafes: list[str]) -> str:
    kinds = ["hold" if "holding" in f else "land" if "landing" in f else f for f in failsafes]
    return ", ".join(kinds) or "-"


def _mission(r: dict[str, Any]) -> str:
    if r["completed"]:
        return "completed"
    error = r.get("error") or ""
    if "offboard is not active" in error:
        return "ended: vehicle failsafe"
    if "SLAM could not initialise" in error:
        return "ended: no frames for SLAM"
    if any(a.startswith("safety guard lands") for a in r["guard_actions"]):
        return "ended: guard landed"
    return f"ended: {error[:60]}" if error else "ended"


def row(r: dict[str, Any]) -> list[str]:
    """One table row of a :meth:`FlightRecord.as_dict`."""
    resumed = "n/a" if r["resumed"] is None else "yes" if r["resumed"] else "no"
    return [
        r["case"],
        _num(r["rmse_m"], ".4f"),
        f"{r['frames_lost']} / {r['frames_sent']}",
        f"{r['setpoint_gaps']} ({_num(r['max_setpoint_gap_s'], '.2f')})",
        _guard(r["guard_actions"]),
        _sitl(r["sitl_failsafes"]),
        f"{_num(r['guard_reaction_s'], '.2f')} / {_num(r['sitl_reaction_s'], '.2f')}",
        resumed,
        _mission(r),
        "CRASH" if r["crashed"] else "no",
        ("yes" if r["landed_safely"] else "NO") + _touchdown(r["touchdown_descent_m_s"]),
    ]


def _touchdown(speed: float | None) -> str:
    return "" if speed is None else f" ({speed:.2f} m/s)"


def markdown(records: Sequence[dict[str, Any]]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(row(r)) + " |" for r in records]
    return "\n".join(lines) + "\n"


def write(records: Sequence[dict[str, Any]], out_dir: Path) -> tuple[Path, Path]:
    """``results.json`` and ``results.md`` in ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    js, md = out_dir / "results.json", out_dir / "results.md"
    js.write_text(json.dumps(list(records), indent=2), encoding="utf-8")
    md.write_text(markdown(records), encoding="utf-8")
    return js, md
