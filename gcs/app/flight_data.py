"""The data a flight and its replay share: the flight plan (:class:`Plan`, the bebop-hover
:class:`FlightPlan`), what a flight observed (:class:`FlightLog`) and which telemetry a frame
was processed with (:class:`FrameInputs`).

Times are vehicle times [s]; a plan's times are relative to the SLAM initialisation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, TypedDict

import numpy as np

from core.mavlink.encodings import SLAM_CAMERA_COMPONENT
from core.settings import Settings
from gcs.app.stream_rates import StreamChange
from gcs.control.planar_hold import STAY, PathPoint
from gcs.record.columns import Columns
from plugins.base import Reference


class Plan(Protocol):
    """A mission's flight plan; times [s] relative to the SLAM initialisation."""

    @property
    def init_altitude_m(self) -> float: ...
    @property
    def settle_s(self) -> float: ...  # the main phase (reference step, forward flight) starts
    @property
    def takeoff_timeout_s(self) -> float: ...
    @property
    def land_timeout_s(self) -> float: ...

    @property
    def end_s(self) -> float: ...

    @property
    def main_phase(self) -> str: ...

    def reference(self, t_since_init_s: float) -> Reference: ...

    def path(self, t_since_init_s: float) -> PathPoint: ...

    def forward_flight(self, t_since_init_s: float) -> bool: ...


@dataclass(frozen=True, slots=True)
class FlightPlan:
    """Altitudes [m] and durations [s] of the bebop-hover flight (thesis Table 5.5 set-up)."""

    init_altitude_m: float = 1.3
    start_altitude_m: float = 1.0
    reference_m: float = 0.48
    settle_s: float = 4.0
    hold_s: float = 30.0
    rmse_after_step_s: float = 8.0  # RMSE of the hold: after the step response has settled
    takeoff_timeout_s: float = 30.0
    land_timeout_s: float = 30.0

    @classmethod
    def from_settings(cls, s: Settings) -> FlightPlan:
        return cls(
            init_altitude_m=s.slam.init_altitude_m,
            start_altitude_m=s.scenario.start_altitude_m,
            reference_m=s.scenario.reference_m,
            hold_s=s.scenario.duration_s,
        )

    def reference(self, t_since_init_s: float) -> Reference:
        if t_since_init_s < self.settle_s:
            return Reference(self.start_altitude_m)
        return Reference(self.reference_m)

    def path(self, t_since_init_s: float) -> PathPoint:
        return STAY

    def forward_flight(self, t_since_init_s: float) -> bool:
        return False

    @property
    def end_s(self) -> float:
        return self.settle_s + self.hold_s

    @property
    def main_phase(self) -> str:
        return f"reference step to {self.reference_m} m"


SIM_TRUTH = "simulator (SIM_STATE)"

LOG_COLUMNS = (
    *("t", "z_ref", "vz_cmd", "alt", "vz", "z_vision", "roll", "pitch", "x", "y"),
    *("truth_x", "truth_y", "truth_z", "truth_vz", "delta_true", "fault_flag", "j"),
)
"""Per-step columns kept in memory for the report: the CSV row plus the true x, y."""
TIMING_COLUMNS = ("latency_ms", "capture_latency_ms", "frame_t_s", "setpoint_wall_s")
"""Per frame answered by a setpoint: frame complete -> setpoint sent and the same from the
frame's capture [ms]; the frame's t_s [s, vehicle] and when its setpoint was sent [s, wall]."""


@dataclass
class FlightLog:
    """What the mission observed, one row per outer-loop step (vehicle time), stored as
    compact float columns (8 bytes per value) so that a long flight's memory stays flat."""

    rows: Columns = field(default_factory=lambda: Columns(LOG_COLUMNS))
    timing: Columns = field(default_factory=lambda: Columns(TIMING_COLUMNS))  # per answered frame
    slam_track: Columns = field(default_factory=lambda: Columns(("slam_track_ms",)))  # per call
    events: list[str] = field(default_factory=list)
    step_time_s: float | None = None
    init_time_s: float | None = None
    landed: bool = False
    landed_by: str | None = None  # "gcs" (its land command) or "vehicle" (its own failsafe)
    armed: bool = False
    slam_lost_frames: int = 0
    stream_changes: list[StreamChange] = field(default_factory=list)  # lowered, asked again
    step_errors: dict[str, int] = field(default_factory=dict)  # vision-step error -> times
    preflight: dict[str, Any] | None = None
    slam_scale: dict[str, float | str | None] | None = None  # ScaleHeight.as_dict at SLAM init
    truth_source: str = SIM_TRUTH  # what the truth_* columns are, when they are filled

    def positions(self, *masks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) SLAM and true positions [m] of the rows that have the truth (and are set in
        every one of ``masks``, boolean per row)."""
        r = self.rows
        slam = np.column_stack([r.column("x"), r.column("y"), r.column("z_vision")])
        truth = np.column_stack([r.column("truth_x"), r.column("truth_y"), r.column("truth_z")])
        known = np.isfinite(truth).all(axis=1) & np.isfinite(slam).all(axis=1)
        for mask in masks:
            known &= mask
        return slam[known], truth[known]


def slam_camera_components(settings: Settings) -> frozenset[int]:
    """The target system's components whose image stream feeds SLAM (the vehicle, camera 1)."""
    return frozenset({settings.link.target_component, SLAM_CAMERA_COMPONENT})


@dataclass(frozen=True, slots=True)
class FrameInputs:
    """What a frame's FRAME_IN note records (``gcs.record.tlog_notes``): the vehicle times [s]
    of the altitude, vertical speed and attitude samples it is processed with, in the control
    loop the guard's ``now`` and last-receive times, and at the SLAM initialisation the range
    sample the scale came from (None: none)."""

    altitude_t_s: float | None
    vz_t_s: float | None
    attitude_t_s: float | None
    guard_now_s: float | None = None
    link_rx_s: float | None = None
    range_t_s: float | None = None


class FlightResult(TypedDict, total=False):
    """summary.json of one ``gcs fly`` run: what flew, its files, and its scores (NaN as
    None; none when it did not fly: then ``armed`` is False, ``landed`` None and ``error``
    says why, if an error stopped it (none for a preflight-only run)). Heights and errors
    [m], latencies and times [ms]; absent keys do not apply to the scenario (bebop-hover:
    detection; table-pass: the table's)."""

    scenario: str
    controller: str
    seed: int
    files: dict[str, str]
    link_lost_packets: int | None
    slam_refine_singular: int  # keyframe refines cut short on a singular system
    video_counters: dict[str, int]
    error: str | None
    armed: bool
    preflight: dict[str, Any] | None

    rmse: float | None
    max_error: float | None
    rmse_vs_slam: float | None
    max_error_vs_slam: float | None
    rmse_against: str | None
    precision: float | None
    recall: float | None
    episode_precision: float | None
    episode_recall: float | None
    fault_episodes: int
    climb_m: float | None
    exit_dip_m: float | None
    gate_fraction: float | None
    over_rows: int
    slam_ate_table_m: float | None
    slam_ate_table_fraction: float | None
    slam_path_table_m: float | None
    slam_ate: float | None
    slam_ate_against: str | None
    slam_ate_fraction: float | None
    slam_rpe: float | None
    slam_z_rmse: float | None
    slam_scale: dict[str, float | str | None] | None
    landed: bool | None
    landed_by: str | None  # "gcs": its land command; "vehicle": the vehicle's own landing
    median_latency_ms: float | None
    p95_latency_ms: float | None
    median_capture_latency_ms: float | None
    p95_capture_latency_ms: float | None
    slam_track_median_ms: float | None
    slam_lost_frames: int
    step_errors: dict[str, int]
    stream_changes: list[dict[str, Any]]  # streams a router or GCS lowered, asked again
    front_camera_frames: int | None
    steps: int
    events: list[str]
