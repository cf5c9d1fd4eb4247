"""One flight of ``gcs fly``: take off, initialise SLAM high, step down to the low reference,
hold it with the chosen law while the ground effect corrupts the altimeter, land.

Times are vehicle times [s] (simulation time on the SITL); the flight plan is relative to the
SLAM initialisation. Every command goes through the :class:`SafetyGuard`.
"""

from __future__ import annotations

import asyncio
import dataclasses
import math
import statistics
import time
from array import array
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from core.camera.calibration import CalibrationError
from core.mavlink.encodings import SLAM_CAMERA_COMPONENT
from core.settings import Settings
from gcs.app.flight_console import FlightConsole, StatusSample
from gcs.app.frame_ack import FrameAck
from gcs.app.frame_pump import FramePump
from gcs.app.front_camera import FrontCameraFeed
from gcs.app.live_state import LiveState, Truth, attitude_quaternion
from gcs.app.preflight import Preflight, PreflightRefused
from gcs.app.slam_scale import ScaleHeight, scale_height
from gcs.app.vehicle_clock import VehicleClock
from gcs.control.outer_loop import OuterLoopStep, StepResult, VisionStepRecord
from gcs.control.planar_hold import STAY, PathPoint
from gcs.control.safety import GuardAction, GuardedCommand, SafetyGuard
from gcs.control.table_pass_laws import VisionGate
from gcs.frames.frame import Frame
from gcs.link.api import HOLD, Attitude, CommandTimeout, LandedState, Vehicle
from gcs.record.columns import Columns
from gcs.record.flight_log import FlightLogWriter
from gcs.record.tlog_notes import TlogNotes
from gcs.slam.slam import MetricMonoSlam, SlamPose
from gcs.viz.rerun_view import FlightView
from plugins.base import Reference


class MissionError(RuntimeError):
    """The flight could not be carried out (the message says at which step and why)."""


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


@dataclass
class FlightLog:
    """What the mission observed, one row per outer-loop step (vehicle time), stored as
    compact float columns (8 bytes per value) so that a long flight's memory stays flat."""

    rows: Columns = field(default_factory=lambda: Columns(LOG_COLUMNS))
    latency_ms: array = field(default_factory=lambda: array("d"))  # frame complete -> setpoint
    capture_latency_ms: array = field(default_factory=lambda: array("d"))  # capture -> setpoint
    frame_t_s: array = field(default_factory=lambda: array("d"))  # each frame's t_s ...
    setpoint_wall_s: array = field(default_factory=lambda: array("d"))  # ... its setpoint sent
    slam_track_ms: array = field(default_factory=lambda: array("d"))
    events: list[str] = field(default_factory=list)
    step_time_s: float | None = None
    init_time_s: float | None = None
    landed: bool = False
    armed: bool = False
    slam_lost_frames: int = 0
    preflight: dict[str, Any] | None = None
    slam_scale: dict[str, Any] | None = None  # ScaleHeight.as_dict of the SLAM initialisation
    truth_source: str = SIM_TRUTH  # what the truth_* columns are, when they are filled

    @property
    def median_latency_ms(self) -> float:
        return statistics.median(self.latency_ms) if self.latency_ms else math.nan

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


def slam_initialised(log: FlightLog, outer: OuterLoopStep, t_s: float, height: ScaleHeight) -> str:
    """Record a SLAM initialisation at frame time ``t_s`` from ``height`` (the log's init time
    and scale, y_r's datum offset into the outer loop); returns the event's text."""
    log.init_time_s = t_s
    log.slam_scale = height.as_dict()
    outer.y_r_datum_offset_m = height.datum_offset_m
    return f"SLAM initialised: {height.describe()}"


def step_record(
    ref: Reference,
    pose: SlamPose,
    step: StepResult,
    guarded: GuardedCommand,
    latency_ms: float,
    att: Attitude | None,
    truth: Truth | None,
    delta_true_m: float | None,
) -> VisionStepRecord:
    """The record of one vision step, with the attitude and truth at the step."""
    det = step.detection
    q = pose.q_body_to_world
    return VisionStepRecord(
        t_s=pose.t_s,  # the frame time (meas.t_s may be later: now_s)
        z_ref_m=ref.z_m,
        y_r_m=step.meas.y_r_m,
        y_i_m_s=step.meas.y_i_m_s,
        slam_pos_m=(float(pose.pos_m[0]), float(pose.pos_m[1]), step.meas.y_v_m),
        slam_q_wxyz=(float(q[0]), float(q[1]), float(q[2]), float(q[3])),
        residual=det.residual,
        j=det.j,
        fault=det.fault,
        delta_hat_m=det.delta_m,
        law_vz_m_s=step.vz_world_m_s,
        sent=guarded.command,
        guard_action=guarded.action,
        latency_ms=latency_ms,
        roll_rad=att.roll_rad if att else None,
        pitch_rad=att.pitch_rad if att else None,
        truth_pos_m=(
            (float(truth.pos_m[0]), float(truth.pos_m[1]), float(truth.pos_m[2])) if truth else None
        ),
        truth_vz_m_s=float(truth.vel_m_s[2]) if truth else None,
        delta_true_m=delta_true_m,
    )


class Mission:
    """Flies one :class:`FlightPlan` with ``outer`` (controller + detector) on ``vehicle``.

    Frames come from the vehicle's MAVLink image stream, or from ``frames`` (a video source
    stamped with the vehicle clock) when flying a real autopilot.
    """

    def __init__(
        self,
        vehicle: Vehicle,
        settings: Settings,
        plan: Plan,
        outer: OuterLoopStep,
        slam: MetricMonoSlam,
        clock: VehicleClock,
        csv: FlightLogWriter,
        view: FlightView,
        frames: AsyncIterator[Frame] | None = None,
        notes: TlogNotes | None = None,
        front_gate: VisionGate | None = None,
        console: FlightConsole | None = None,
        arm: bool = True,
    ) -> None:
        """``arm`` False: run the preflight only (a real vehicle is armed on request only)."""
        self.vehicle = vehicle
        self.settings = settings
        self.plan = plan
        self.outer = outer
        self.slam = slam
        self.clock = clock
        self.csv = csv
        self.view = view
        self.frames = frames
        self.notes = notes
        self.guard = SafetyGuard(settings.safety)
        latency = settings.clock.gcs_latency_s  # the built-in SITL waits for acks
        self.frame_ack = (
            None
            if latency is None
            else FrameAck(vehicle, clock, latency, 1.0 / settings.camera.rate_hz)
        )
        self.console = console or FlightConsole(None, echo=False)
        self.arm = arm
        self.phase = "connect"
        self.live = LiveState(
            vehicle, clock, on_text=lambda t: self.console.vehicle_text(t.severity, t.text)
        )
        self.pump = FramePump(slam_camera_components(settings))
        self.front = (
            None
            if front_gate is None
            else FrontCameraFeed(vehicle, front_gate, self.live, self._forward_flight)
        )
        self.log = FlightLog()
        self._altitude_source: str = "altitude"  # y_r's source, the preflight's choice
        self._last_vision_z_m: float | None = None
        self._guard_state: tuple[GuardAction, str] = (GuardAction.FLY, "")
        self._hold_since: float | None = None
        self._tasks: list[asyncio.Task[Any]] = []
        self._last_step: StepResult | None = None
        self._last_vz_cmd: float | None = None
        self._frames_mark: tuple[int, float] = (0, time.monotonic())

    # ---- helpers --------------------------------------------------------------------------
    def _event(self, text: str, level: str = "INFO") -> None:
        self.log.events.append(f"t={self.clock.now():.2f} s: {text}")
        self.view.event(self.clock.now(), text, level)
        self.console.event(text, level)

    def _frame_rate_hz(self) -> float | None:
        """Frames per vehicle second since the previous status line."""
        n0, w0 = self._frames_mark
        n, w = self.pump.received, time.monotonic()
        self._frames_mark = (n, w)
        return (n - n0) / ((w - w0) * self.clock.rate) if w > w0 else None

    def _status(self, force: bool = False) -> None:
        """The live status line (printed about once a second)."""
        if not (force or self.console.due()):
            return
        step = self._last_step
        alt = self.live.altitude
        self.console.status(
            StatusSample(
                t_s=self.clock.now(),
                phase=self.phase,
                y_r_m=alt.y_r_m if alt is not None else None,
                z_vision_m=self._last_vision_z_m,
                j=step.detection.j if step is not None else None,
                fault=step.detection.fault if step is not None else None,
                vz_cmd_m_s=self._last_vz_cmd,
                latency_ms=self.log.latency_ms[-1] if self.log.latency_ms else None,
                frame_rate_hz=self._frame_rate_hz(),
            )
        )

    def _wall(self, vehicle_s: float) -> float:
        """A vehicle-time duration as wall seconds."""
        return vehicle_s / self.clock.rate

    async def _wait_for(self, what: str, condition: Any, timeout_s: float) -> None:
        deadline = time.monotonic() + self._wall(timeout_s)
        while not condition():
            self._status()
            if time.monotonic() > deadline:
                texts = "; ".join(list(self.live.status_texts)[-3:]) or "no STATUSTEXT"
                raise MissionError(f"timed out after {timeout_s} s waiting for {what} ({texts})")
            await asyncio.sleep(self._wall(0.05))

    def _check_tasks(self) -> None:
        """Raise MissionError when a background feed (frames) died."""
        for task in self._tasks:
            if task.done() and not task.cancelled() and task.exception() is not None:
                raise MissionError(f"frame source failed: {task.exception()}")

    def _forward_flight(self, t_s: float) -> bool:
        """The plan commands level forward flight at vehicle time ``t_s``."""
        t0 = self.log.init_time_s
        return t0 is not None and self.plan.forward_flight(t_s - t0)

    def _settled_near(self, target_m: float, tol_fraction: float = 0.15) -> bool:
        """Altitude within ``tol_fraction`` of ``target_m`` and vertical speed ~0."""
        a, vz = self.live.altitude, self.live.vz_m_s
        return (
            a is not None
            and vz is not None
            and abs(a.y_r_m - target_m) < tol_fraction * target_m
            and abs(vz) < 0.05
        )

    # ---- phases ---------------------------------------------------------------------------
    async def run(self) -> FlightLog:
        self.live.start()
        feed = (
            self.pump.from_mavlink(self.vehicle)
            if self.frames is None
            else self.pump.from_source(self.frames)
        )
        self._tasks.append(asyncio.create_task(feed))
        if self.front is not None:
            self._tasks.append(asyncio.create_task(self.front.run(self._wall(1.0))))
        try:
            await self._preflight()
            if not self.arm:
                self._event("preflight passed; not arming (pass --arm to fly)")
                return self.log
            await self._take_off()
            await self._initialise_slam()
            await self._control_loop()
        finally:
            if self.log.armed:
                await self._land()
            self._status(force=True)
            await self.live.stop()
            for task in self._tasks:
                task.cancel()
        return self.log

    async def _preflight(self) -> None:
        """Streams, altitude source, EKF origin, health, frames, SLAM (gcs/app/preflight.py)."""
        self.phase = "preflight"
        check = Preflight(
            self.vehicle,
            self.settings,
            self.pump,
            self._wall,
            self._event,
            self.plan.init_altitude_m,
            lambda: attitude_quaternion(self.live.attitude) if self.live.attitude else None,
        )
        try:
            report = await check.run(
                MetricMonoSlam(self.slam.frame_camera, self.settings.slam),
                lambda: list(self.live.status_texts),
            )
        except PreflightRefused as err:
            self.log.preflight = check.report.as_dict()
            raise MissionError(f"refusing to arm: {err}") from None
        finally:
            self._check_tasks()
        self.log.preflight = report.as_dict()
        assert report.altitude_source is not None and report.vz_source is not None
        self._altitude_source = report.altitude_source
        self.live.follow_altitude(report.altitude_source, report.vz_source)

    async def _take_off(self) -> None:
        self.phase = "take-off"
        await self._wait_for("vehicle telemetry", lambda: self.live.altitude is not None, 10.0)
        self.log.armed = True  # from here on the mission always ends with a landing
        await self.vehicle.action.arm()
        self._event("armed")
        await self.vehicle.action.takeoff(self.plan.init_altitude_m)
        await self._wait_for(
            f"take-off to {self.plan.init_altitude_m} m",
            lambda: self._settled_near(self.plan.init_altitude_m),
            self.plan.takeoff_timeout_s,
        )
        await self.vehicle.offboard.start(HOLD)
        assert self.live.altitude is not None  # waited for above
        self._event(f"offboard at {self.live.altitude.y_r_m:.2f} m")

    def _scale_height(self) -> ScaleHeight:
        """The height SLAM is scaled from now (``slam.scale_source``, gcs.app.slam_scale)."""
        live = self.live
        assert live.altitude is not None and live.attitude is not None
        if self.settings.slam.scale_source == "altitude":
            height = scale_height(live.altitude, self._altitude_source, None, live.attitude)
            return dataclasses.replace(height, why_not_range="slam.scale_source: altitude")
        return scale_height(live.altitude, self._altitude_source, live.range, live.attitude)

    async def _initialise_slam(self) -> None:
        """Hover high (faultless altimeter) and build the metric map from one height: the
        range sensor's or y_r (:meth:`_scale_height`); y_r's datum offset against it is taken
        out of y_r by the outer loop from then on."""
        self.phase = "SLAM init"
        for _ in range(50):
            self._check_tasks()
            rf = await self.pump.next(self._wall(1.0))
            if rf is None or self.live.attitude is None or self.live.altitude is None:
                continue
            height = self._scale_height()
            self._frame_note(rf.frame, self._frame_inputs(range_t_s=height.range_t_s))
            q = attitude_quaternion(self.live.attitude)
            try:
                ok = self.slam.initialise(rf.frame.image, rf.frame.t_s, height.height_m, q)
            except CalibrationError as err:
                raise MissionError(f"SLAM cannot use these frames: {err}") from None
            if ok:
                self._event(slam_initialised(self.log, self.outer, rf.frame.t_s, height))
                return
        raise MissionError("SLAM could not initialise: no textured frame with telemetry arrived")

    async def _control_loop(self) -> None:
        assert self.log.init_time_s is not None
        t_init = self.log.init_time_s
        last_vision_s: float | None = t_init
        wish = HOLD
        period_s = 1.0 / self.settings.safety.setpoint_rate_hz
        self.phase = "settle"
        while True:
            rf = await self.pump.next(self._wall(period_s))
            if rf is not None and self.frame_ack is not None:
                self.frame_ack.received(rf.frame)
            now = self.clock.now()
            if rf is not None:
                t = rf.frame.t_s
                self.clock.observe(t)
                ref = self.plan.reference(t - t_init)
                if self.log.step_time_s is None and t - t_init >= self.plan.settle_s:
                    self.log.step_time_s = t
                    self.phase = "hold"
                    self._event(self.plan.main_phase)
                if t - t_init >= self.plan.end_s:
                    self._event("hold complete")
                    return
                now = max(now, t)
                inputs = self._frame_inputs(now)
                tracked = self._vision_step(rf, ref, self.plan.path(t - t_init), now)
                wish = tracked[1].wish if tracked is not None else HOLD
                if tracked is not None:
                    last_vision_s = t
                    self._last_step = tracked[1]
            guarded = self.guard.apply(
                now, wish, self._altitude_estimate(), last_vision_s, self.live.last_rx_vehicle_s
            )
            await self.vehicle.offboard.set_velocity(guarded.command)
            if rf is not None:  # recording after the send: it never delays the command
                sent_wall_s = time.monotonic()
                if self.frame_ack is not None:
                    self.frame_ack.send(rf.frame)
                latency_ms = (sent_wall_s - rf.received_wall_s) * 1e3
                self.log.latency_ms.append(latency_ms)
                self.log.frame_t_s.append(rf.frame.t_s)
                self.log.setpoint_wall_s.append(sent_wall_s)
                if rf.frame.latency_s is not None:
                    self.log.capture_latency_ms.append(latency_ms + rf.frame.latency_s * 1e3)
                self._frame_note(rf.frame, inputs)
                self._show_camera(rf.frame)  # the keypoints of this frame's track
                self.slam.update_map()  # the keyframe work, off the frame -> setpoint path
                if tracked is not None:
                    self._record(self._step_record(ref, *tracked, guarded, latency_ms))
            self._last_vz_cmd = guarded.command.vz_m_s
            self._status()
            if guarded.action is GuardAction.LAND:
                self._event(f"safety guard lands: {guarded.reason}", "WARN")
                return
            self._report_guard(now, guarded)

    def _report_guard(self, now: float, guarded: GuardedCommand) -> None:
        """An event when the guard starts holding, changes its reason, or resumes control."""
        state = (guarded.action, guarded.reason)
        if state == self._guard_state:
            return
        if guarded.action is GuardAction.HOLD:
            frozen = self.pump.frozen_run
            detail = f" (camera frozen: {frozen} identical frames)" if frozen else ""
            self._event(f"safety guard holds: {guarded.reason}{detail}", "WARN")
            if self._hold_since is None:
                self._hold_since = now
        elif self._hold_since is not None:
            self._event(f"safety guard resumes control after {now - self._hold_since:.2f} s")
            self._hold_since = None
        self._guard_state = state

    def _frame_inputs(
        self, guard_now_s: float | None = None, range_t_s: float | None = None
    ) -> FrameInputs:
        """The sample times of the telemetry now and, in the control loop, the guard's times
        (at the SLAM initialisation the range sample's)."""
        alt, att = self.live.altitude, self.live.attitude
        return FrameInputs(
            alt.t_s if alt is not None else None,
            self.live.vz_time_s,
            att.vehicle_time_s if att is not None else None,
            guard_now_s,
            self.live.last_rx_vehicle_s if guard_now_s is not None else None,
            range_t_s,
        )

    def _frame_note(self, frame: Frame, inputs: FrameInputs) -> None:
        """The .tlog record (for replay) of which frame was processed with which inputs,
        written after the frame's setpoint; frames of a video source are recorded too (the
        MAVLink image stream is in the .tlog already)."""
        if self.notes is None:
            return
        if self.frames is not None:
            self.notes.frame_image(frame.t_s, frame.seq, frame.image)
        i = inputs
        self.notes.frame_taken(
            frame.t_s,
            i.altitude_t_s,
            i.vz_t_s,
            i.attitude_t_s,
            i.guard_now_s,
            i.link_rx_s,
            i.range_t_s,
        )

    def _altitude_estimate(self) -> float | None:
        """The SLAM altitude of the last tracked frame (for the guard's envelope) [m]."""
        return self._last_vision_z_m

    def _vision_step(
        self, rf: Any, ref: Reference, path: PathPoint, now_s: float
    ) -> tuple[SlamPose, StepResult] | None:
        """SLAM + outer loop on one frame: the pose and the step, or None when vision is not
        good (SLAM lost, or no altitude / vertical speed yet). ``now_s``: the vehicle time the
        frame's command is computed at (the guard's, recorded in the frame's note, so a replay
        gives the laws the same time)."""
        frame = rf.frame
        att = self.live.attitude
        q = attitude_quaternion(att) if att is not None else None
        t0 = time.perf_counter()
        pose = self.slam.track(frame.image, frame.t_s, q)
        self.log.slam_track_ms.append((time.perf_counter() - t0) * 1e3)
        if not pose.ok or self.live.altitude is None or self.live.vz_m_s is None:
            self.log.slam_lost_frames += 1
            return None
        self._last_vision_z_m = float(pose.pos_m[2])
        step = self.outer.step(
            pose,
            ref,
            self.live.altitude,
            self.live.vz_m_s,
            att.yaw_rad if att is not None else 0.0,
            path,
            now_s=now_s,
        )
        return pose, step

    def _show_camera(self, frame: Frame) -> None:
        """The frame with the SLAM's keypoints of its last track."""
        self.view.camera(frame, self.slam.keypoints_px, self.slam.inlier_mask)

    def _step_record(
        self,
        ref: Reference,
        pose: SlamPose,
        step: StepResult,
        guarded: GuardedCommand,
        latency_ms: float,
    ) -> VisionStepRecord:
        """The record of one vision step, with the attitude and (simulator) truth now."""
        live = self.live
        return step_record(
            ref, pose, step, guarded, latency_ms, live.attitude, live.truth, live.delta_true_m
        )

    def _record(self, rec: VisionStepRecord) -> None:
        """One step into the CSV, the .tlog notes, the report's rows and rerun."""
        row = rec.flight_log_row()
        self.csv.write(row)
        if self.notes is not None:
            self.notes.write(rec.t_s, row)
        self.log.rows.append(rec.report_row())
        truth = None if rec.truth_pos_m is None else np.array(rec.truth_pos_m)
        self.view.poses(rec.t_s, np.array(rec.slam_pos_m), np.array(rec.slam_q_wxyz), truth)
        self.view.slam_map(rec.t_s, self.slam.map)
        self.view.signals(rec.t_s, rec.signals())

    async def _land(self) -> None:
        """Stop offboard and land; waits for the landed state (never raises). A land command
        that is not acknowledged (the link is down) is sent again until ``land_timeout_s``:
        giving up after one command's retries would leave the vehicle hovering in GUIDED /
        OFFBOARD with nobody commanding it (found by a 10 s link loss on ArduCopter)."""
        self.phase = "landing"
        deadline = time.monotonic() + self._wall(self.plan.land_timeout_s)
        try:
            while True:
                try:
                    await self.vehicle.action.land()
                    break
                except CommandTimeout as err:
                    if self.live.landed is LandedState.ON_GROUND or time.monotonic() > deadline:
                        raise
                    self._event(f"land command not acknowledged, sending again ({err})", "WARN")
            self._event("landing")
            await self._wait_for(
                "landed state",
                lambda: self.live.landed is LandedState.ON_GROUND,
                self.plan.land_timeout_s,
            )
            self.log.landed = True
            self._event("landed")
        except Exception as err:  # a failed landing is reported, never hides the flight data
            if self.live.landed is LandedState.ON_GROUND:  # e.g. its own failsafe landed it
                self.log.landed = True
                self._event(f"on the ground (land command: {err})", "WARN")
            else:
                self._event(f"landing not confirmed: {err}", "ERROR")
