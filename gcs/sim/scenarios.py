"""Scenario specifications for the lock-step runner; ``hover-ge`` is thesis Table 5.4's set-up."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

THESIS_CONTROLLER_PARAMS: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {
        "pd": {"kp1": 1.0, "kd1": 0.1},
        "ftc1": {"kp1": 1.0, "kd1": 0.1, "ka_pos": 0.3, "ka_neg": 0.1},
        "ftc2": {"kp1": 1.0, "kd1": 0.1, "ke": 1.7, "ks": 0.01},
        "multi": {"kp1": 1.0, "kd1": 0.1},
    }
)
"""Thesis 5.2.3 simulation gains (multi-controller: Table 5.2, the constructor defaults)."""


@dataclass(frozen=True)
class ScenarioSpec:
    """Everything a hover-near-the-ground run needs. SI units, z up, times in seconds.

    Sampling structure (thesis 5.2.3): physics ``physics_dt_s``, inner loop (altimeter
    sample + velocity PI) ``inner_period_s``, outer loop ``outer_period_s``; the altimeter
    publishes to the outer loop every ``altimeter_period_s``; vision samples the true
    altitude every ``vision_period_s`` with ``vision_noise_m`` noise and ``vision_delay_s``
    delay; y_i is the true vertical speed plus ``inertial_noise_m_s`` noise.

    ``thrust_limited``: False is the thesis's unbounded double integrator (eq. 5.8); True
    clips thrust to [0, thrust_to_weight * m g] in the inner PI (with anti-windup).

    Metrics: ``rmse_from_s`` starts the RMSE window (see ``gcs.sim.metrics``), and a fault
    counts as present when |delta| >= ``truth_threshold_m``.
    """

    name: str
    duration_s: float = 30.0
    start_altitude_m: float = 1.0
    reference_m: float = 0.5
    mass_kg: float = 0.5
    gravity_m_s2: float = 9.81
    rotor_radius_m: float = 0.0762
    arm_length_m: float = 0.12
    thrust_to_weight: float = 2.5
    thrust_limited: bool = False
    ground_effect: str = "thesis"
    ground_effect_params: Mapping[str, Any] = field(default_factory=dict)
    fault: str = "scheduled"
    fault_params: Mapping[str, Any] = field(default_factory=dict)
    altimeter_period_s: float = 0.2
    altimeter_noise_m: float = 0.0
    physics_dt_s: float = 0.001
    inner_period_s: float = 0.01
    outer_period_s: float = 0.05
    kp2: float = 10.0
    ki2: float = 10.0
    inner_max_vz_m_s: float = 1.0
    vision_period_s: float = 0.05
    vision_delay_s: float = 0.0
    vision_noise_m: float = 0.0
    inertial_noise_m_s: float = 0.0
    detector: str = "residual"
    detector_params: Mapping[str, Any] = field(
        default_factory=lambda: {"w": (2.0, 0.5), "j_th": 0.2}
    )
    controller_params: Mapping[str, Mapping[str, Any]] = field(
        default_factory=lambda: THESIS_CONTROLLER_PARAMS
    )
    rmse_from_s: float = 5.0
    truth_threshold_m: float = 0.01

    def __post_init__(self) -> None:
        ratio = self.outer_period_s / self.inner_period_s
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError("outer_period_s must be a whole multiple of inner_period_s")
        if not 0.0 <= self.rmse_from_s < self.duration_s:
            raise ValueError("rmse_from_s must be in [0, duration_s)")


def hover_ge(fault: str = "scheduled") -> ScenarioSpec:
    """Thesis 5.2.3 / Table 5.4: reference 0.5 m from 1 m at rest, 0.5 kg, kp1 = 1, kd1 = 0.1,
    kp2 = ki2 = 10, W = diag(2, 0.5), J_th = 0.2, ka+ = 0.3, ka- = 0.1, ke = 1.7, ks = 0.01,
    30 s, faults U[0.01, 0.2] m at 5-6, 15-17, 25-28 s, loops 0.01 / 0.05 s, altitude shared
    every 0.2 s. The thesis's sensors are noise-free zero-order holds, so are these.
    ``fault`` = "stochastic_ge" swaps in the stochastic GE fault model (default parameters).
    """
    return ScenarioSpec(
        name="hover-ge" if fault == "scheduled" else f"hover-ge/{fault}", fault=fault
    )


SCENARIOS = {"hover-ge": hover_ge}
