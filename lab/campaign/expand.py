"""A campaign spec -> the list of independent run tasks, each with a run key (a hash of its
inputs and seed), and an up-front check that every distinct run can be built."""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gcs.scenarios import make_controller, make_detector
from lab.campaign.overrides import OverrideError, build_spec
from lab.campaign.spec import CampaignSpec
from lab.sim.runner import build_vehicle
from plugins.registry import UnknownPluginError


@dataclass(frozen=True, slots=True)
class RunTask:
    """One simulation: the built-in ``scenario`` with ``overrides`` (path, value) applied in
    order, controller row ``controller``, ``seed``; ``point`` are the grid's (path, value)
    pairs (the table's input columns); ``key`` identifies the inputs and seed."""

    key: str
    scenario: str
    controller: str
    seed: int
    overrides: tuple[tuple[str, Any], ...]
    point: tuple[tuple[str, Any], ...]


def canonical_value(value: Any) -> Any:
    """Grid/set values in one canonical form: numbers as float, lists as tuples."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int | float):
        return float(value)
    if isinstance(value, list | tuple):
        return tuple(canonical_value(v) for v in value)
    if isinstance(value, dict):
        return {k: canonical_value(v) for k, v in value.items()}
    raise OverrideError(f"unsupported value {value!r} ({type(value).__name__})")


def run_key(scenario: str, controller: str, seed: int, overrides: Sequence[tuple[str, Any]]) -> str:
    """First 20 hex digits of the SHA-256 of the canonical JSON of the run's inputs."""
    blob = json.dumps(
        {"scenario": scenario, "controller": controller, "seed": seed,
         "overrides": [[p, v] for p, v in overrides]},
        sort_keys=True, separators=(",", ":"),
    )  # fmt: skip
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def grid_points(grid: dict[str, list[Any]]) -> list[tuple[tuple[str, Any], ...]]:
    """The Cartesian product of the grid, in file order (last key fastest)."""
    keys = list(grid)
    combos = itertools.product(*(grid[k] for k in keys))
    return [
        tuple((k, canonical_value(v)) for k, v in zip(keys, combo, strict=True)) for combo in combos
    ]


def check_disjoint(paths: Sequence[str]) -> None:
    """OverrideError if one override path is inside another (their order would matter)."""
    for a in paths:
        for b in paths:
            if a != b and b.startswith(a + "."):
                raise OverrideError(f"override paths overlap: {a!r} contains {b!r}")


def expand(campaign: CampaignSpec) -> list[RunTask]:
    """Every (scenario, grid point, controller, seed) run of ``campaign``, validated. The
    overrides of a run are sorted by path (no path may contain another), so the run key does
    not depend on the order of the file's keys."""
    check_disjoint([*campaign.set, *campaign.grid])
    fixed = tuple((k, canonical_value(v)) for k, v in campaign.set.items())
    tasks: list[RunTask] = []
    for scenario in campaign.scenarios:
        for point in grid_points(campaign.grid):
            overrides = tuple(sorted(fixed + point))
            controllers = validate(scenario, overrides, campaign.controllers)
            for controller in controllers:
                for seed in campaign.seed_list():
                    key = run_key(scenario, controller, seed, overrides)
                    tasks.append(RunTask(key, scenario, controller, seed, overrides, point))
    keys = [t.key for t in tasks]
    if len(set(keys)) != len(keys):
        raise OverrideError("the campaign repeats a run (duplicate scenario/grid/seed entries)")
    return tasks


def validate(
    scenario: str, overrides: Sequence[tuple[str, Any]], controllers: Sequence[str] | None
) -> list[str]:
    """Build the scenario, its vehicle (GE and fault plugins) and every asked controller and
    detector once, so a bad name or parameter fails before any run; returns the rows."""
    where = f"{scenario} with {dict(overrides)}" if overrides else scenario
    try:
        spec = build_spec(scenario, dict(overrides))
        rows = list(spec.controllers) if controllers is None else list(controllers)
        build_vehicle(spec, np.random.default_rng(0))
        for row in rows:
            make_controller(spec, row)
            make_detector(spec, row)
    except (OverrideError, UnknownPluginError) as err:
        raise OverrideError(f"{where}: {err}") from None
    except (TypeError, ValueError) as err:
        raise OverrideError(f"{where}: {err}") from None
    return rows
