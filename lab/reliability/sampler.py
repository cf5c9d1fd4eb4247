"""Memory and CPU of processes over time, read from Linux ``/proc`` (no extra dependency).

``ProcessSampler.sample()`` returns, per process, resident memory [MB], its anonymous part
(the heaps: what a leak grows; the rest is mapped files such as library code, paged in as it is
first run, and shared memory) and CPU use since the previous sample [fraction of one core]."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

_TICKS_PER_S = os.sysconf("SC_CLK_TCK")


def resident_mb(pid: int) -> tuple[float, float] | None:
    """Resident set size and its anonymous part (``RssAnon``) [MB] of ``pid`` (None if it is
    gone)."""
    try:
        lines = Path(f"/proc/{pid}/status").read_text().splitlines()
    except OSError:
        return None
    fields = (line.partition(":") for line in lines)
    kb = {k: int(v.split()[0]) for k, _, v in fields if k in ("VmRSS", "RssAnon")}
    if "VmRSS" not in kb:
        return None
    return kb["VmRSS"] / 1024.0, kb.get("RssAnon", kb["VmRSS"]) / 1024.0


def cpu_s(pid: int) -> float | None:
    """User + system CPU time [s] of ``pid`` (None if it is gone)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat[stat.rindex(")") + 2 :].split()  # the command name may contain spaces
    return (int(fields[11]) + int(fields[12])) / _TICKS_PER_S


def children(pid: int) -> list[int]:
    """Direct child processes of ``pid``."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        if int(stat[stat.rindex(")") + 2 :].split()[1]) == pid:
            out.append(int(entry.name))
    return out


@dataclass(frozen=True, slots=True)
class ProcessSample:
    rss_mb: float
    anon_mb: float
    cpu_fraction: float


class ProcessSampler:
    """Samples processes by name -> pid; CPU is the mean since the previous sample."""

    def __init__(self) -> None:
        self._last: dict[int, tuple[float, float]] = {}

    def sample(self, pids: dict[str, int]) -> dict[str, ProcessSample]:
        now = time.monotonic()
        out = {}
        for name, pid in pids.items():
            rss, cpu = resident_mb(pid), cpu_s(pid)
            if rss is None or cpu is None:
                continue
            prev = self._last.get(pid)
            self._last[pid] = (now, cpu)
            fraction = (cpu - prev[1]) / (now - prev[0]) if prev and now > prev[0] else 0.0
            out[name] = ProcessSample(*rss, fraction)
        return out
