"""One flight of ``gcs fly``: take off, initialise SLAM high, step down to the low reference,
hold it with the chosen law while the ground effect corrupts the altimeter, land.

The mission keeps the flight phases (preflight, take-off, SLAM initialisation, the plan's
steps, landing) and the live I/O; each frame's command is the one
:class:`~gcs.app.vision_step.VisionStep` (also ``gcs replay``'s), recorded by the one
:class:`~gcs.app.step_recorder.StepRecorder`. Times are vehicle times [s] (simulation time on
the SITL); the flight plan is relative to the SLAM initialisation.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import time
from collections.abc import AsyncIterator, Callable

from core.camera.calibration import CalibrationError
from core.settings import Settings
from gcs.app.flight_console import FlightConsole, StatusSample
from gcs.app.flight_data import FlightLog, FrameInputs, Plan, slam_camera_components
from gcs.app.frame_ack import FrameAck
from gcs.app.frame_pump import FramePump
from gcs.app.front_camera import FrontCameraFeed
from gcs.app.heap import fill_numpy_buffer_cache, trim_heap_periodically
from gcs.app.live_state import LiveState, attitude_quaternion
from gcs.app.preflight import Preflight, PreflightRefused
from gcs.app.slam_scale import ScaleHeight, range_height, scale_height
from gcs.app.step_recorder import StepRecorder
from gcs.app.vehicle_clock import VehicleClock
from gcs.app.vision_step import StepError, Telemetry, VisionStep
from gcs.control.outer_loop import OuterLoopStep
from gcs.control.safety import GuardAction, GuardedCommand
from gcs.control.table_pass_laws import VisionGate
from gcs.frames.frame import Frame
from gcs.link.api import HOLD, CommandTimeout, Vehicle
from gcs.record.flight_log import FlightLogWriter
from gcs.record.tlog_notes import TlogNotes
from gcs.slam.slam import MetricMonoSlam
from gcs.viz.rerun_view import FlightView


class MissionError(RuntimeError):
    """The flight could not be carried out (the message says at which step and why)."""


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
        self.slam = slam
        self.clock = clock
        self.view = view
        self.frames = frames
        self.notes = notes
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
            else FrontCameraFeed(
                vehicle, front_gate, self.live, self._forward_flight, self._front_gate_error
            )
        )
        self.log = FlightLog()
        self.vision = VisionStep(plan, slam, outer, settings.safety, self.log)
        self.recorder = StepRecorder(csv, self.log, notes, view, slam)
        self._altitude_source: str = "altitude"  # y_r's source, the preflight's choice
        self._guard_state: tuple[GuardAction, str] = (GuardAction.FLY, "")
        self._hold_since: float | None = None
        self._tasks: list[asyncio.Task[None]] = []
        self._last_vz_cmd: float | None = None
        self._last_latency_ms: float | None = None  # frame -> setpoint, the newest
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
        step = self.vision.last_step
        alt = self.live.altitude
        self.console.status(
            StatusSample(
                t_s=self.clock.now(),
                phase=self.phase,
                y_r_m=alt.y_r_m if alt is not None else None,
                z_vision_m=self.vision.last_vision_z_m,
                j=step.detection.j if step is not None else None,
                fault=step.detection.fault if step is not None else None,
                vz_cmd_m_s=self._last_vz_cmd,
                latency_ms=self._last_latency_ms,
                frame_rate_hz=self._frame_rate_hz(),
            )
        )

    def _wall(self, vehicle_s: float) -> float:
        """A vehicle-time duration as wall seconds."""
        return vehicle_s / self.clock.rate

    async def _wait_for(self, what: str, condition: Callable[[], bool], timeout_s: float) -> None:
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

    def _settled_near(self, target_m: float, tol_m: float) -> bool:
        """Altitude within ``tol_m`` of ``target_m`` [m] and vertical speed ~0."""
        a, vz = self.live.altitude, self.live.vz_m_s
        return (
            a is not None and vz is not None and abs(a.y_r_m - target_m) < tol_m and abs(vz) < 0.05
        )

    def _range_now_m(self) -> float | None:
        """The tilt-corrected downward range [m], None when there is none or it is unusable."""
        a, rng, att = self.live.altitude, self.live.range, self.live.attitude
        if a is None or rng is None or att is None:
            return None
        return range_height(rng, att, a.t_s)[0]

    def _range_agrees(self, armed_at_m: float, floor_range_m: float, tol_m: float) -> bool:
        """The altitude's climb since it read ``armed_at_m`` [m] on the ground matches the
        range's since it read ``floor_range_m`` within ``tol_m`` [m]; True without a usable
        range (nothing to check).

        PX4's EKF2 can coast far above the vehicle after a take-off on a faulted barometer
        (its ground-effect dead zone hides the readings below its estimate for 10 s after the
        take-off ramp, EKF2_GND_EFF_DZ) and then return to the barometer at once; the SLAM map
        scaled and its y_r datum taken during that window would be wrong."""
        height, a = self._range_now_m(), self.live.altitude
        if height is None or a is None:
            return True
        return abs((height - floor_range_m) - (a.y_r_m - armed_at_m)) < tol_m

    # ---- phases ---------------------------------------------------------------------------
    async def run(self) -> FlightLog:
        self.live.start()
        feed = (
            self.pump.from_mavlink(self.vehicle)
            if self.frames is None
            else self.pump.from_source(self.frames)
        )
        self._tasks.append(asyncio.create_task(feed))
        fill_numpy_buffer_cache()  # flat memory: numpy's bounded cache full before the flight
        self._tasks.append(asyncio.create_task(trim_heap_periodically()))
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
            if self.frame_ack is not None:
                self.frame_ack.end()  # a paced vehicle need not wait for its timeout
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
            self.clock.now,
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
            if check.watch is not None:  # it goes on in flight: lowered streams asked again
                self.log.stream_changes = check.watch.changes
                self._tasks.append(check.watch_task)  # type: ignore[arg-type]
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
        # The autopilot climbs to the take-off altitude above its altitude at arming (PX4:
        # home + MIS_TAKEOFF_ALT, navigator/takeoff.cpp; ArduPilot: above home), which near the
        # floor may read high or low by the ground-effect fault: the goal is relative to it.
        assert self.live.altitude is not None  # waited for above
        climb_m = self.plan.init_altitude_m
        goal_m = self.live.altitude.y_r_m + climb_m
        armed_at_m, tol_m = goal_m - climb_m, 0.15 * climb_m
        floor_m = self._range_now_m() or 0.0  # the builtin's 5 cm on the floor is below its min
        await self.vehicle.action.takeoff(climb_m)
        await self._wait_for(
            f"take-off to {climb_m} m (altitude {goal_m:.2f} m, the range agreeing)",
            lambda: (
                self._settled_near(goal_m, tol_m) and self._range_agrees(armed_at_m, floor_m, tol_m)
            ),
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
            try:
                initialised = self.vision.initialise(rf.frame, height, self.live.attitude)
            except CalibrationError as err:
                raise MissionError(f"SLAM cannot use these frames: {err}") from None
            if initialised is not None:
                self._event(initialised)
                return
        raise MissionError("SLAM could not initialise: no textured frame with telemetry arrived")

    async def _control_loop(self) -> None:
        """One :class:`VisionStep` per frame (the last wish re-guarded when none comes in a
        setpoint period), its command sent, then recorded; until the plan ends or the guard
        lands."""
        period_s = 1.0 / self.settings.safety.setpoint_rate_hz
        self.phase = "settle"
        while True:
            rf = await self.pump.next(self._wall(period_s))
            if rf is not None and self.frame_ack is not None:
                self.frame_ack.received(rf.frame)
            now = self.clock.now()
            outcome = None
            if rf is None:
                guarded = self.vision.without_frame(now, self.live.last_rx_vehicle_s)
                if self.frame_ack is not None:
                    self.frame_ack.no_frame()
            else:
                t = rf.frame.t_s
                self.clock.observe(t, rf.received_wall_s)
                if self.vision.finished(t):
                    self._event("hold complete")
                    return
                now = max(now, t)
                inputs = self._frame_inputs(now)
                outcome = self.vision.step(rf.frame, self._telemetry(), now)
                self._step_error(outcome.error)
                if outcome.main_phase_started:
                    self.phase = "hold"
                    self._event(self.plan.main_phase)
                guarded = outcome.guarded
            await self.vehicle.offboard.set_velocity(guarded.command)
            if rf is not None and outcome is not None:  # recording after the send
                sent_wall_s = time.monotonic()
                if self.frame_ack is not None:
                    self.frame_ack.send(rf.frame)
                latency_ms = (sent_wall_s - rf.received_wall_s) * 1e3
                capture_s = rf.frame.latency_s  # capture -> frame complete, when known
                self.log.timing.append(
                    {
                        "latency_ms": latency_ms,
                        "capture_latency_ms": None
                        if capture_s is None
                        else latency_ms + capture_s * 1e3,
                        "frame_t_s": rf.frame.t_s,
                        "setpoint_wall_s": sent_wall_s,
                    }
                )
                self._last_latency_ms = latency_ms
                self._frame_note(rf.frame, inputs)
                self._show_camera(rf.frame)  # the keypoints of this frame's track
                self._step_error(self.vision.update_map())  # off the frame -> setpoint path
                rec = outcome.record(latency_ms, self.live.truth, self.live.delta_true_m)
                if rec is not None:
                    self.recorder.record(rec)
            self._last_vz_cmd = guarded.command.vz_m_s
            self._status()
            if guarded.action is GuardAction.LAND:
                self._event(f"safety guard lands: {guarded.reason}", "WARN")
                return
            self._report_guard(now, guarded)

    def _step_error(self, error: StepError | None) -> None:
        """An event (report, gcs.log with the traceback) the first time an error occurs; the
        guard treats the frame as vision lost, the log counts the repeats."""
        if error is None or not error.first:
            return
        self._event(f"vision step error: {error.describe()} ({error.consequence})", "ERROR")
        self.console.event(error.traceback.rstrip(), "ERROR")

    def _front_gate_error(self, err: Exception) -> None:
        """An exception of the forward camera's gate (CNN, FoE), reported as a step error."""
        stage, consequence = "forward camera gate (CNN, FoE)", "the gate keeps its last state"
        self._step_error(self.vision.caught(stage, err, consequence))

    def _telemetry(self) -> Telemetry:
        """The telemetry a frame is processed with: the newest samples."""
        live = self.live
        return Telemetry(live.altitude, live.vz_m_s, live.attitude, live.last_rx_vehicle_s)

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
        written after the frame's setpoint; its pixels too where the .tlog does not have
        them (a video source's frame, or every frame into the side file)."""
        if self.notes is None:
            return
        jpeg = frame.jpeg if self.frames is None else None  # a video frame: encode it
        self.notes.frame(frame.t_s, frame.seq, frame.image, jpeg)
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

    def _show_camera(self, frame: Frame) -> None:
        """The frame with the SLAM's keypoints of its last track."""
        self.view.camera(frame, self.slam.keypoints_px, self.slam.inlier_mask)

    async def _land(self) -> None:
        """Stop offboard and land; waits for the landed state (never raises). A land command
        that is not acknowledged (the link is down) is sent again until ``land_timeout_s``:
        giving up after one command's retries would leave the vehicle hovering in GUIDED /
        OFFBOARD with nobody commanding it (found by a 10 s link loss on ArduCopter). A land
        that fails leaves the vehicle to its own failsafe, watched in telemetry."""
        self.phase = "landing"
        deadline = time.monotonic() + self._wall(self.plan.land_timeout_s)
        acks = None if self.frame_ack is None else asyncio.create_task(self._ack_frames())
        try:
            while True:
                try:
                    await self.vehicle.action.land()
                    break
                except CommandTimeout as err:
                    if self.live.on_the_ground or time.monotonic() > deadline:
                        raise
                    self._event(f"land command not acknowledged, sending again ({err})", "WARN")
            self._event("landing")
            await self._wait_for(
                "landed state", lambda: self.live.on_the_ground, self.plan.land_timeout_s
            )
            self.log.landed, self.log.landed_by = True, "gcs"
            self._event("landed")
        except Exception as err:  # a failed landing is reported, never hides the flight data
            await self._watch_own_landing(err)
        finally:
            if acks is not None:
                acks.cancel()

    async def _ack_frames(self) -> None:
        """While landing no setpoint answers a frame: ack each at once, so that a paced vehicle
        does not stop for its 2 s wall timeout (its streams would pause and read as lowered)."""
        assert self.frame_ack is not None
        self.frame_ack.answer_unanswered()
        while True:
            rf = await self.pump.next(self._wall(1.0 / self.settings.safety.setpoint_rate_hz))
            if rf is None:
                self.frame_ack.no_frame()  # a lost ack: FRAME_NONE releases the vehicle
            else:
                self.frame_ack.received(rf.frame)
                self.frame_ack.send(rf.frame)

    async def _watch_own_landing(self, err: Exception) -> None:
        """After a failed land: stop the setpoint stream (the vehicle's offboard-loss
        failsafe takes over) and watch its telemetry for ``land_timeout_s``: the summary
        says what the vehicle did (on the ground: EXTENDED_SYS_STATE ON_GROUND or disarmed)."""
        self._event(f"landing failed ({err}); watching for the vehicle's own landing", "WARN")
        with contextlib.suppress(Exception):
            await self.vehicle.offboard.halt()
        deadline = time.monotonic() + self._wall(self.plan.land_timeout_s)
        while not self.live.on_the_ground and time.monotonic() < deadline:
            self._status()
            await asyncio.sleep(self._wall(0.05))
        if self.live.on_the_ground:
            self.log.landed, self.log.landed_by = True, "vehicle"
            self._event(f"on the ground, landed by the vehicle itself ({err})", "WARN")
        else:
            self._event(f"landing not confirmed: {err}", "ERROR")
