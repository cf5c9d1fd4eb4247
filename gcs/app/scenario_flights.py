"""A scenario as ``gcs fly`` flies it (:class:`ScenarioFlight`): its vehicle set-up, flight plan
(:class:`~gcs.app.flight_data.Plan`), outer loop and scores. Two scenarios fly:

- ``bebop-hover`` (thesis Table 5.5): step down to 0.48 m and hold while the ground effect
  corrupts the altimeter; controllers pd / ftc1 / ftc2 / multi (+ _kf rows).
- ``table-pass`` (thesis 5.3 / 6.3): fly forward at constant height over a table; the range
  sensor jumps by the table height; laws of :mod:`gcs.control.table_pass_laws` (uncorrected, pd,
  ftc-residual, ftc-cnn, ftc-cnn+residual, ftc-foe). The CNN and FoE gates read the forward
  camera (MAVLink component 101); SLAM reads the downward camera.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Protocol, cast

import numpy as np

from core.camera.model import CameraModel
from core.settings import Settings
from gcs.app.flight_data import FlightLog, FlightPlan, FlightResult, Plan
from gcs.app.flight_metrics import altitude_scores, trajectory_error
from gcs.control.outer_loop import OuterLoopStep
from gcs.control.planar_hold import STAY, PathPoint, PlanarHold
from gcs.control.table_pass_laws import LAWS, VisionGate, make_law
from gcs.ge_vision.table_cases import CASES, TablePassCase
from gcs.scenarios import SCENARIOS, from_settings, make_controller, make_detector
from plugins.base import Reference

FLY_TABLE_X0_M = 1.3
"""Near edge of the table ahead of the take-off point [m]: out of the downward camera's view at
the SLAM initialisation up to 1.5 m (its forward edge sees about 0.7 x height ahead)."""


class ScenarioFlight(Protocol):
    """One scenario as ``gcs fly`` flies it; ``label`` names it in reports (with its case)."""

    label: str

    def controllers(self) -> tuple[str, ...]: ...

    def vehicle_settings(self, settings: Settings, controller: str) -> Settings: ...

    def plan(self, settings: Settings) -> Plan: ...

    def outer_loop(self, settings: Settings, controller: str, seed: int) -> OuterLoopStep: ...

    def scores(self, log: FlightLog, plan: Plan) -> FlightResult: ...

    def command_windows(self, log: FlightLog, plan: Plan) -> dict[str, np.ndarray]:
        """Row masks over which the command's quality is scored, by score-name prefix."""
        ...


class BebopHover:
    """Thesis Table 5.5 on the SITL (or a real vehicle): the rows of the scenario's table, each
    built from the settings with the scenario's values beneath
    (:func:`gcs.scenarios.from_settings`)."""

    label = "bebop-hover"

    def __init__(self) -> None:
        self.spec = SCENARIOS["bebop-hover"]()

    def controllers(self) -> tuple[str, ...]:
        return tuple(self.spec.controllers)

    def vehicle_settings(self, settings: Settings, controller: str) -> Settings:
        return settings

    def plan(self, settings: Settings) -> Plan:
        return FlightPlan.from_settings(settings)

    def outer_loop(self, settings: Settings, controller: str, seed: int) -> OuterLoopStep:
        spec = from_settings(settings, self.label)
        return OuterLoopStep(
            make_controller(spec, controller),
            make_detector(spec, controller),
            PlanarHold(),
            y_i_from_vision=settings.preflight.vertical_speed == "vision",
        )

    def scores(self, log: FlightLog, plan: Plan) -> FlightResult:
        assert isinstance(plan, FlightPlan)
        step = log.step_time_s if log.step_time_s is not None else math.inf
        s = altitude_scores(
            log.rows,
            step + plan.rmse_after_step_s,
            self.spec.truth_threshold_m,
            log.truth_source,
        )
        keys = ("rmse", "max_error", "rmse_vs_slam", "max_error_vs_slam", "rmse_against")
        scores = {k: s[k] for k in keys if k in s} | {
            "precision": s["precision"],
            "recall": s["recall"],
            "episode_precision": s["episode_precision"],
            "episode_recall": s["episode_recall"],
            "fault_episodes": s.get("fault_episodes", 0),  # absent when too short to score
        }
        return cast(FlightResult, scores)  # altitude_scores' keys, typed here

    def command_windows(self, log: FlightLog, plan: Plan) -> dict[str, np.ndarray]:
        """The RMSE's window: from ``rmse_after_step_s`` after the step."""
        assert isinstance(plan, FlightPlan)
        step = log.step_time_s if log.step_time_s is not None else math.inf
        return {"cmd_": log.rows.column("t") >= step + plan.rmse_after_step_s}


@dataclass(frozen=True, slots=True)
class TablePassPlan:
    """Take off to the case height, initialise SLAM there (over the floor: the altimeter is
    right), hover ``settle_s``, fly forward at the case speed until ``beyond_m`` past the table,
    hover ``tail_s``. Heights and distances [m], speeds [m/s], times [s]."""

    case: TablePassCase
    settle_s: float = 3.0
    beyond_m: float = 0.3
    tail_s: float = 3.0
    takeoff_timeout_s: float = 30.0
    land_timeout_s: float = 30.0

    @property
    def init_altitude_m(self) -> float:
        return self.case.height_m

    @property
    def travel_s(self) -> float:
        return (self.case.table.x1_m + self.beyond_m) / self.case.speed_m_s

    @property
    def end_s(self) -> float:
        return self.settle_s + self.travel_s + self.tail_s

    @property
    def main_phase(self) -> str:
        return f"forward at {self.case.speed_m_s} m/s over the table"

    def reference(self, t_since_init_s: float) -> Reference:
        return Reference(self.case.height_m)

    def path(self, t_since_init_s: float) -> PathPoint:
        moving_s = t_since_init_s - self.settle_s
        if moving_s <= 0.0:
            return STAY
        v = self.case.speed_m_s
        if moving_s >= self.travel_s:
            return PathPoint((v * self.travel_s, 0.0))
        return PathPoint((v * moving_s, 0.0), (v, 0.0))

    def forward_flight(self, t_since_init_s: float) -> bool:
        """Level forward flight is being commanded (the FoE gate's condition)."""
        return self.settle_s + 0.5 <= t_since_init_s < self.settle_s + self.travel_s


class TablePass:
    """Thesis 5.3 / 6.3 over MAVLink: a table in the SITL's world, the range jump, and the
    forward camera streamed when the law needs it."""

    def __init__(self, case: str) -> None:
        if case not in CASES:
            raise ValueError(f"unknown table-pass case {case!r}; choose one of: {', '.join(CASES)}")
        self.label = f"table-pass/{case}"
        self.case = dataclasses.replace(CASES[case], table_x0_m=FLY_TABLE_X0_M)

    def controllers(self) -> tuple[str, ...]:
        return tuple(LAWS)

    def vehicle_settings(self, settings: Settings, controller: str) -> Settings:
        """``settings`` with the table, the range-jump fault and (for the vision gates) the
        forward camera."""
        law = LAWS.get(controller)
        if law is None:
            raise ValueError(
                f"unknown table-pass law {controller!r}; choose one of: {', '.join(LAWS)}"
            )
        data = settings.model_dump(mode="python")
        data["world"]["boxes"] = [self.case.table.as_box()]
        data["altimeter"]["fault"] = {
            "name": "range_surface_jump",
            "params": {"range_weight": self.case.range_weight},
        }
        data["front_camera"]["enabled"] = law.needs_front_camera
        # The guard's vz clamp up to the vehicle's own limit (as in-process): a tighter clamp
        # cuts the compensation while the inner loop follows the range jump at once (at the
        # guard's default 0.5 m/s a 1 m jump would take 2 s to compensate).
        safety = data["safety"]
        safety["max_vz_m_s"] = max(safety["max_vz_m_s"], data["inner_loop"]["max_vz_m_s"])
        return Settings.model_validate(data)

    def plan(self, settings: Settings) -> TablePassPlan:
        return TablePassPlan(self.case)

    def outer_loop(self, settings: Settings, controller: str, seed: int) -> OuterLoopStep:
        """The law's plugin and the gate's residual detector with the ``controller`` and
        ``detector`` sections' params on top of the law's when they name the same plugins."""
        foe_rng = np.random.default_rng(np.random.SeedSequence([seed, 101]))
        front = CameraModel.from_settings(settings.front_camera)
        ctrl, det = settings.controller, settings.detector
        law, gate = make_law(
            controller,
            front,
            foe_rng,
            controller_params=ctrl.params if ctrl.name == LAWS[controller].controller else None,
            residual_params=det.params if det.name == "residual" else None,
            inner_loop=settings.inner_loop,
        )
        return OuterLoopStep(law, gate, PlanarHold())

    def scores(self, log: FlightLog, plan: Plan) -> FlightResult:
        """Height error z_ref - true z while the vehicle is over the table: RMSE, peak, and the
        climb above the flight height; the dip below it after the table (the range sensor jumps
        back); the gate's share of the table time; SLAM's ATE (rigidly aligned) from the
        table's near edge to the end of the hold, and as a share of that true path."""
        rows, table = log.rows, self.case.table
        x, z, z_ref = rows.column("truth_x"), rows.column("truth_z"), rows.column("z_ref")
        over = (x >= table.x0_m) & (x <= table.x1_m) & np.isfinite(z)
        after = (x > table.x1_m) & np.isfinite(z)
        if not over.any():
            return {
                "rmse": math.nan,
                "max_error": math.nan,
                "climb_m": math.nan,
                "over_rows": 0,
                "rmse_against": f"{log.truth_source} (none over the table)",
            }
        e = (z_ref - z)[over]
        gated = rows.column("fault_flag")[over] > 0.5
        end_s = (log.init_time_s or 0.0) + plan.end_s
        slam, truth = log.positions(x >= table.x0_m, rows.column("t") <= end_s)
        traj = trajectory_error(slam, truth)
        return {
            "rmse": float(np.sqrt(np.mean(e * e))),
            "max_error": float(np.max(np.abs(e))),
            "climb_m": float(np.max(z[over]) - self.case.height_m),
            "exit_dip_m": float(self.case.height_m - np.min(z[after])) if after.any() else math.nan,
            "gate_fraction": float(np.mean(gated)),
            "over_rows": int(over.sum()),
            "slam_ate_table_m": traj.ate_m,
            "slam_ate_table_fraction": traj.ate_fraction,
            "slam_path_table_m": traj.path_length_m,
            "rmse_against": log.truth_source,
        }

    def command_windows(self, log: FlightLog, plan: Plan) -> dict[str, np.ndarray]:
        """The whole vision phase, over the table, and after its far edge (the range sensor's
        jump back: where a bang-bang compensation chatters)."""
        x, table = log.rows.column("truth_x"), self.case.table
        return {
            "cmd_": np.isfinite(log.rows.column("t")),
            "cmd_table_": (x >= table.x0_m) & (x <= table.x1_m),
            "cmd_after_edge_": x > table.x1_m,
        }


def scenario_flight(name: str, case: str = "6.3") -> ScenarioFlight:
    """The scenario ``name`` (``case``: the table-pass case, 5.3 or 6.3)."""
    if name == "bebop-hover":
        return BebopHover()
    if name == "table-pass":
        return TablePass(case)
    raise ValueError(f"unknown scenario {name!r}; choose one of: bebop-hover, table-pass")


def front_gate(outer: OuterLoopStep) -> VisionGate | None:
    """The vision gate of a table-pass outer loop that reads the forward camera, else None."""
    gate = outer.detector
    if isinstance(gate, VisionGate) and (gate.cnn is not None or gate.foe is not None):
        return gate
    return None
