"""The tuning file (YAML), validated with pydantic (unknown keys and bad values are errors
naming the key). ``problem`` picks the section that must be present:

- ``reduced_pd`` (thesis 4.1, Table 4.3): section ``reduced``;
- ``full_backstepping`` (thesis 4.2, cost 4.30): section ``full``;
- ``scenario`` (a lock-step scenario row, e.g. FTC 1 on stochastic GE faults): ``scenario``.

``runs`` lists the optimisers to compare: method ``cg`` (Polak-Ribiere), ``bfgs`` or
``lbfgsb`` (scipy), each with gradient ``forward`` (eq. 4.7, n + 1 simulations), ``central``
(2n) or ``adjoint`` (4.5-4.6, reduced_pd only). See ``tuning/*.yaml`` in ``campaigns/``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from core.yaml_input import describe_validation, read_yaml
from lab.campaign.spec import ExecutorName, SeedRange
from lab.tune.signals import ShapedNoise


class TuneSpecError(ValueError):
    """A tuning file that cannot be used; the message names the key and why."""


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SignalSpec(Strict):
    """A stochastic test signal (4.31): shaping filter order 1 or 2, cut-off [rad/s],
    generator variance sigma_RN^2, damping xi (order 2), hold period [s] (default: the step)."""

    order: Literal[1, 2]
    cutoff_rad_s: float = Field(gt=0.0)
    variance: float = Field(ge=0.0)
    xi: float = Field(1.0 / math.sqrt(2.0), gt=0.0)
    hold_s: float | None = Field(None, gt=0.0)

    def noise(self) -> ShapedNoise:
        return ShapedNoise(self.order, self.cutoff_rad_s, self.variance, self.xi, self.hold_s)


class RunSpec(Strict):
    method: Literal["cg", "bfgs", "lbfgsb"] = "cg"
    gradient: Literal["forward", "central", "adjoint"] = "forward"


class ReducedSection(Strict):
    """Reduced model (4.1) + PD (4.15), cost (4.16); defaults: the Table 4.3 set-up."""

    initial: list[float] = Field(default_factory=lambda: [1.5] * 8, min_length=8, max_length=8)
    x0: list[float] = Field(
        default_factory=lambda: [0.0, 0.0, math.pi / 4, math.pi / 4, math.pi / 4, 0.0, 0.0, 0.0],
        min_length=8, max_length=8,
    )  # fmt: skip
    refs: list[float] = Field(
        default_factory=lambda: [1.0, 0.0, 0.0, math.pi / 6], min_length=4, max_length=4
    )
    r_weight: float = Field(1e-5, ge=0.0)
    duration_s: float = Field(5.0, gt=0.0, le=600.0)
    dt_s: float = Field(0.01, gt=0.0)
    signal_seed: int = Field(0, ge=0)
    z_ref_signal: SignalSpec | None = None
    rate_disturbance: list[SignalSpec] | None = Field(None, min_length=3, max_length=3)
    input_disturbance: list[SignalSpec] | None = Field(None, min_length=4, max_length=4)
    compare_table_4_3: bool = True


class FullSection(Strict):
    """Full model (4.20) + backstepping (4.24)-(4.29), cost (4.30); defaults: thesis 4.2.7."""

    initial: list[float] = Field(
        default_factory=lambda: [1.0] * 6 + [5.0] * 6, min_length=12, max_length=12
    )
    p_ref: list[float] = Field(default_factory=lambda: [1.0, 1.0, 1.0], min_length=3, max_length=3)
    psi_ref: float = 0.0
    gamma_u: list[float] = Field(default_factory=lambda: [1.0] * 3, min_length=3, max_length=3)
    gamma_tau: list[float] = Field(default_factory=lambda: [1.0] * 3, min_length=3, max_length=3)
    r_weight: float = Field(1e-5, ge=0.0)
    duration_s: float = Field(10.0, gt=0.0, le=600.0)
    dt_s: float = Field(0.02, gt=0.0)
    signal_seed: int = Field(0, ge=0)
    reference_signal: list[SignalSpec] | None = Field(None, min_length=3, max_length=3)
    torque_disturbance: list[SignalSpec] | None = Field(None, min_length=3, max_length=3)


class ParamSpec(Strict):
    """A tuned scenario parameter: override path, start value, bounds (upper null: none)."""

    path: str
    initial: float
    lower: float
    upper: float | None = None


class ScenarioSection(Strict):
    """Mean RMSE over ``train_seeds`` of ``controller`` on ``scenario`` (with ``set``); the
    result is judged on ``test_seeds`` against the start and ``baseline`` (another row)."""

    scenario: str
    controller: str
    set: dict[str, Any] = Field(default_factory=dict)
    params: list[ParamSpec] = Field(min_length=1)
    train_seeds: SeedRange | list[int]
    test_seeds: SeedRange | list[int]
    baseline: str | None = None

    @model_validator(mode="after")
    def _disjoint(self) -> ScenarioSection:
        if set(seed_list(self.train_seeds)) & set(seed_list(self.test_seeds)):
            raise ValueError("train_seeds and test_seeds must not overlap")
        return self


def seed_list(seeds: SeedRange | list[int]) -> list[int]:
    if isinstance(seeds, SeedRange):
        return list(range(seeds.start, seeds.start + seeds.count))
    return list(seeds)


class TuneSpec(Strict):
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", max_length=100)
    problem: Literal["reduced_pd", "full_backstepping", "scenario"]
    runs: list[RunSpec] = Field(default_factory=lambda: [RunSpec()], min_length=1)
    fd_step: float = Field(1e-6, gt=0.0)
    max_iter: int = Field(200, ge=1, le=100_000)
    gtol: float = Field(1e-5, ge=0.0)
    ftol: float = Field(1e-12, ge=0.0)
    executor: ExecutorName = "local"
    workers: int | None = Field(None, ge=1, le=4096)
    address: str | None = None
    reduced: ReducedSection | None = None
    full: FullSection | None = None
    scenario: ScenarioSection | None = None

    @model_validator(mode="after")
    def _sections(self) -> TuneSpec:
        section = {"reduced_pd": "reduced", "full_backstepping": "full", "scenario": "scenario"}
        want = section[self.problem]
        extra = [s for s in section.values() if s != want and getattr(self, s) is not None]
        if extra:
            raise ValueError(f"problem {self.problem} takes section {want!r}, not {extra}")
        if self.problem != "reduced_pd" and any(r.gradient == "adjoint" for r in self.runs):
            raise ValueError("the adjoint gradient is implemented for problem reduced_pd only")
        return self

    def section(self) -> ReducedSection | FullSection | ScenarioSection:
        if self.problem == "reduced_pd":
            return self.reduced or ReducedSection()
        if self.problem == "full_backstepping":
            return self.full or FullSection()
        if self.scenario is None:
            raise TuneSpecError("problem scenario needs a 'scenario' section")
        return self.scenario


def parse_tuning(data: Any, source: str = "<tuning>") -> TuneSpec:
    if not isinstance(data, dict):
        raise TuneSpecError(f"{source}: a tuning file must be a mapping")
    try:
        spec = TuneSpec.model_validate(data)
        spec.section()
    except ValidationError as err:
        raise TuneSpecError(f"{source}: invalid tuning spec\n{describe_validation(err)}") from None
    return spec


def load_tuning(path: str | Path) -> TuneSpec:
    return parse_tuning(read_yaml(path, TuneSpecError, "tuning"), str(path))
