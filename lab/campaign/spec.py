"""The campaign file (YAML), validated with pydantic: unknown keys and bad values are errors
that name the key.

```yaml
name: ftc-vs-magnitude            # results go to campaign-results/<name> unless ``out`` is set
scenarios: [hover-ge]             # built-in scenario names (gcs.scenarios.SCENARIOS)
controllers: [pd, ftc1, ftc2]     # rows of every scenario (default: all of each scenario's)
seeds: {start: 0, count: 10}      # or a list: [0, 1, 5]
set:                              # overrides applied to every run (lab.campaign.overrides)
  fault: stochastic_ge
grid:                             # Cartesian product of these overrides
  fault_params.magnitude_m: [0.1, 0.2, 0.3]
  vision_delay_s: [0.0, 0.05]
executor: local                   # local | ray | serial (in-process, for debugging)
workers: 2                        # default: the machine's CPU count
address: null                     # ray cluster address; null starts a local ray
```
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from core.yaml_input import describe_validation, read_yaml

ExecutorName = Literal["local", "ray", "serial"]


class CampaignSpecError(ValueError):
    """A campaign file that cannot be used; the message names the key and why."""


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SeedRange(Strict):
    """Seeds start, start + 1, ..., start + count - 1."""

    start: int = Field(0, ge=0)
    count: int = Field(ge=1, le=1_000_000)


class CampaignSpec(Strict):
    """One campaign: see the module for the file format."""

    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", max_length=100)
    scenarios: list[str] = Field(min_length=1)
    controllers: list[str] | None = Field(None, min_length=1)
    seeds: SeedRange | list[int]
    set: dict[str, Any] = Field(default_factory=dict)
    grid: dict[str, list[Any]] = Field(default_factory=dict)
    executor: ExecutorName = "local"
    workers: int | None = Field(None, ge=1, le=4096)
    address: str | None = None
    out: Path | None = None

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, v: SeedRange | list[int]) -> SeedRange | list[int]:
        if isinstance(v, list):
            if not v:
                raise ValueError("give at least one seed")
            if any(s < 0 for s in v) or len(set(v)) != len(v):
                raise ValueError("seeds must be distinct non-negative integers")
        return v

    @field_validator("grid")
    @classmethod
    def _grid(cls, v: dict[str, list[Any]]) -> dict[str, list[Any]]:
        for key, values in v.items():
            if not values:
                raise ValueError(f"grid.{key}: give at least one value")
        return v

    def seed_list(self) -> list[int]:
        if isinstance(self.seeds, SeedRange):
            return list(range(self.seeds.start, self.seeds.start + self.seeds.count))
        return list(self.seeds)

    def out_dir(self) -> Path:
        return self.out if self.out is not None else Path("campaign-results") / self.name


def parse_campaign(data: Any, source: str = "<campaign>") -> CampaignSpec:
    """Validate a decoded campaign mapping; CampaignSpecError lists every offending key."""
    if not isinstance(data, dict):
        raise CampaignSpecError(
            f"{source}: a campaign must be a mapping, got {type(data).__name__}"
        )
    overlap = sorted(set(data.get("set") or {}) & set(data.get("grid") or {}))
    if overlap:
        raise CampaignSpecError(f"{source}: keys both in set and grid: {overlap}")
    try:
        return CampaignSpec.model_validate(data)
    except ValidationError as err:
        raise CampaignSpecError(f"{source}: invalid campaign\n{describe_validation(err)}") from None


def load_campaign(path: str | Path) -> CampaignSpec:
    """Read and validate a campaign YAML file."""
    return parse_campaign(read_yaml(path, CampaignSpecError, "campaign"), str(path))
