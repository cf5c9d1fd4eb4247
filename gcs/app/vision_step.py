"""One vision step, the same code for ``gcs fly`` and ``gcs replay``: a camera frame, the
telemetry it is processed with and the time now -> the guarded command and the step's record.

SLAM tracks the frame; with a good pose and the altitude and vertical speed known, the outer
loop (detector, altitude law, x-y / yaw hold) follows the plan's reference and path; the
safety guard turns its wish (HOLD without vision) into the command to send. Vehicle times [s];
the plan's times are relative to the SLAM initialisation.

No exception ends a flight here: one raised by the SLAM (track, keyframe refine), the detector
or the law is caught at the step and the frame counts as vision lost (the guard holds, then
lands, as for a lost SLAM); it comes back as a :class:`StepError` with its traceback and is
counted in ``FlightLog.step_errors``.
"""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass

from core.settings import SafetySettings
from gcs.app.flight_data import FlightLog, Plan
from gcs.app.live_state import Truth, attitude_quaternion
from gcs.app.slam_scale import ScaleHeight
from gcs.control.outer_loop import AltimeterSample, OuterLoopStep, StepResult, VisionStepRecord
from gcs.control.safety import GuardedCommand, SafetyGuard
from gcs.frames.frame import Frame
from gcs.link.api import HOLD, Attitude, VelocitySetpoint
from gcs.slam.slam import MetricMonoSlam, SlamPose
from plugins.base import Reference

LOST = "the frame is held as vision lost"


@dataclass(frozen=True, slots=True)
class Telemetry:
    """The vehicle's samples a frame is processed with (None: none yet): the altitude y_r,
    the vertical speed y_i [m/s, up], the attitude and the vehicle time [s] of the newest
    message from the vehicle (the guard's link watchdog)."""

    altitude: AltimeterSample | None
    vz_m_s: float | None
    attitude: Attitude | None
    link_rx_s: float | None


@dataclass(frozen=True, slots=True)
class StepError:
    """An exception caught in a vision step: in which part (``stage``), what (``text``: type
    and message), what it did to the flight (``consequence``), its ``traceback``; ``first``:
    the first time this stage and text occurred in the flight (repeats are only counted)."""

    stage: str
    text: str
    consequence: str
    traceback: str
    first: bool

    def describe(self) -> str:
        return f"{self.stage} failed: {self.text}"


@dataclass(frozen=True, slots=True)
class StepOutcome:
    """What one step decided: the plan's reference, the SLAM pose, the outer loop's step
    (None: vision not good, SLAM lost or no altitude / vertical speed yet, or ``error``) and
    the command after the guard; ``main_phase_started``: this frame started the plan's main
    phase; ``pose`` is None when the SLAM raised."""

    ref: Reference
    pose: SlamPose | None
    step: StepResult | None
    guarded: GuardedCommand
    attitude: Attitude | None
    main_phase_started: bool = False
    error: StepError | None = None

    def record(
        self, latency_ms: float, truth: Truth | None, delta_true_m: float | None
    ) -> VisionStepRecord | None:
        """The step's record (None without a step): ``latency_ms`` from the frame's arrival to
        its sent setpoint, the truth and true altimeter fault (a simulator's) at the step."""
        if self.step is None or self.pose is None:
            return None
        return step_record(
            self.ref,
            self.pose,
            self.step,
            self.guarded,
            latency_ms,
            self.attitude,
            truth,
            delta_true_m,
        )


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


class VisionStep:
    """The vision steps of one flight: SLAM initialisation, then one :meth:`step` per frame.

    Holds what carries from frame to frame: the last good vision pose's time and altitude and
    the last wish (re-guarded by :meth:`without_frame` when no frame came in time).
    """

    def __init__(
        self,
        plan: Plan,
        slam: MetricMonoSlam,
        outer: OuterLoopStep,
        safety: SafetySettings,
        log: FlightLog,
    ) -> None:
        self.plan = plan
        self.slam = slam
        self.outer = outer
        self.guard = SafetyGuard(safety)
        self.log = log
        self.last_vision_s: float | None = None
        self.last_vision_z_m: float | None = None  # the guard's altitude estimate [m]
        self.last_step: StepResult | None = None
        self._wish: VelocitySetpoint = HOLD
        self._error_keys: dict[tuple[str, str], str] = {}  # (stage, exception type) -> key

    def initialise(self, frame: Frame, height: ScaleHeight, attitude: Attitude) -> str | None:
        """Build the metric map from ``frame`` at ``height`` (the log's init time and scale,
        y_r's datum offset into the outer loop); the event's text, None: not initialised (no
        texture). Raises :class:`~core.camera.calibration.CalibrationError` for frames the
        camera model does not fit."""
        q = attitude_quaternion(attitude)
        if not self.slam.initialise(frame.image, frame.t_s, height.height_m, q):
            return None
        self.last_vision_s = frame.t_s
        self.log.init_time_s = frame.t_s
        self.log.slam_scale = height.as_dict()
        self.outer.y_r_datum_offset_m = height.datum_offset_m
        return f"SLAM initialised: {height.describe()}"

    def since_init_s(self, t_s: float) -> float:
        """Vehicle time ``t_s`` [s] relative to the SLAM initialisation."""
        assert self.log.init_time_s is not None, "a vision step before the SLAM initialisation"
        return t_s - self.log.init_time_s

    def finished(self, t_s: float) -> bool:
        """The plan ends before a frame taken at ``t_s`` [s]."""
        return self.since_init_s(t_s) >= self.plan.end_s

    def step(self, frame: Frame, telemetry: Telemetry, now_s: float) -> StepOutcome:
        """SLAM, outer loop and guard on one frame; ``now_s`` is the vehicle time the command
        goes out at (the guard's, and the laws' ``now_s``)."""
        since = self.since_init_s(frame.t_s)
        ref = self.plan.reference(since)
        started = self.log.step_time_s is None and since >= self.plan.settle_s
        if started:
            self.log.step_time_s = frame.t_s
        att = telemetry.attitude
        q = attitude_quaternion(att) if att is not None else None
        step, error = None, None
        t0 = time.perf_counter()
        try:
            pose: SlamPose | None = self.slam.track(frame.image, frame.t_s, q)
        except Exception as err:
            pose, error = None, self.caught("SLAM track", err, LOST)
        self.log.slam_track.append({"slam_track_ms": (time.perf_counter() - t0) * 1e3})
        if (
            pose is not None
            and pose.ok
            and telemetry.altitude is not None
            and telemetry.vz_m_s is not None
        ):
            yaw = att.yaw_rad if att is not None else 0.0
            path = self.plan.path(since)
            try:
                step = self.outer.step(
                    pose, ref, telemetry.altitude, telemetry.vz_m_s, yaw, path, now_s
                )
            except Exception as err:
                error = self.caught("outer loop (detector, law, x-y hold)", err, LOST)
            else:
                self.last_vision_z_m = float(pose.pos_m[2])
                self.last_vision_s = frame.t_s
                self.last_step = step
        elif error is None:
            self.log.slam_lost_frames += 1
        self._wish = step.wish if step is not None else HOLD
        guarded = self.without_frame(now_s, telemetry.link_rx_s)
        return StepOutcome(ref, pose, step, guarded, att, started, error)

    def without_frame(self, now_s: float, link_rx_s: float | None) -> GuardedCommand:
        """The last wish through the guard at ``now_s`` [s] (no frame came in time)."""
        return self.guard.apply(
            now_s, self._wish, self.last_vision_z_m, self.last_vision_s, link_rx_s
        )

    def update_map(self) -> StepError | None:
        """The SLAM's keyframe work for the last frame, off the frame -> setpoint path (an
        exception in it is caught: the map stays as it was)."""
        try:
            self.slam.update_map()
        except Exception as err:
            return self.caught("SLAM map update", err, "the map stays as it was")
        return None

    def caught(self, stage: str, err: Exception, consequence: str) -> StepError:
        """Count ``err`` (raised in ``stage``, with that ``consequence``) in the log and
        describe it, with its traceback. Errors of one stage and exception type count as one
        (named by the first one's message), so a message that changes from frame to frame
        neither floods the report nor grows the log."""
        text = f"{type(err).__name__}: {err}"
        kind = (stage, type(err).__name__)
        first = kind not in self._error_keys
        key = self._error_keys.setdefault(kind, f"{stage} failed: {text}")
        self.log.step_errors[key] = self.log.step_errors.get(key, 0) + 1
        trace = "".join(traceback.format_exception(err))
        return StepError(stage, text, consequence, trace, first)
