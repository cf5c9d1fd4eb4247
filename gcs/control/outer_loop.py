"""One vision-rate step of the outer loop: SLAM pose -> measurements -> detector -> altitude law
-> x-y / yaw hold -> the wished velocity setpoint (the safety guard is applied by the caller),
and :class:`VisionStepRecord`, the one record of a step that feeds the flight-log CSV, the
.tlog notes, rerun and the report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numpy.typing import ArrayLike

from core.camera.model import quat_to_rotation
from gcs.control.planar_hold import STAY, PathPoint, PlanarHold, world_to_heading_frame
from gcs.control.safety import GuardAction
from gcs.link.api import VelocitySetpoint
from gcs.slam.slam import SlamPose
from plugins.base import AltitudeMeasurements, Detection, Detector, OuterLoop, Reference
from plugins.detectors.sampled_rate import SampledRate


def yaw_of(q_body_to_world: ArrayLike) -> float:
    """Heading [rad] (ZYX yaw) of a body->world quaternion [w, x, y, z]."""
    r = quat_to_rotation(q_body_to_world)
    return math.atan2(r[1, 0], r[0, 0])


@dataclass(frozen=True, slots=True)
class AltimeterSample:
    """The autopilot's altitude y_r [m, up] and when it was sampled (vehicle time) [s]."""

    t_s: float
    y_r_m: float


@dataclass(frozen=True, slots=True)
class StepResult:
    meas: AltitudeMeasurements
    detection: Detection
    wish: VelocitySetpoint
    vz_world_m_s: float


@dataclass(frozen=True, slots=True)
class VisionStepRecord:
    """What one vision step saw and decided, in the order it ran. Vehicle time [s]; world frame
    z up [m, m/s, rad].

    Inputs: ``t_s`` (frame time), ``z_ref_m``, the altimeter's ``y_r_m``, the vertical speed
    ``y_i_m_s``, the SLAM position ``slam_pos_m`` (its z is z_vision) and attitude
    ``slam_q_wxyz`` (body to world, [w, x, y, z]); detector: ``residual``
    (r1, r2), ``j``, ``fault``, ``delta_hat_m``; commands: ``law_vz_m_s`` (the law's vz before
    the guard) and ``sent`` (the setpoint after it, ``guard_action``); ``latency_ms`` from the
    frame's arrival to the sent setpoint. Context at the step: ``roll_rad`` / ``pitch_rad``
    and, from a simulator, ``truth_pos_m`` / ``truth_vz_m_s`` and ``delta_true_m``.
    """

    t_s: float
    z_ref_m: float
    y_r_m: float
    y_i_m_s: float
    slam_pos_m: tuple[float, float, float]
    slam_q_wxyz: tuple[float, float, float, float]
    residual: tuple[float, float]
    j: float
    fault: bool
    delta_hat_m: float
    law_vz_m_s: float
    sent: VelocitySetpoint
    guard_action: GuardAction
    latency_ms: float
    roll_rad: float | None
    pitch_rad: float | None
    truth_pos_m: tuple[float, float, float] | None
    truth_vz_m_s: float | None
    delta_true_m: float | None

    @property
    def z_vision_m(self) -> float:
        return self.slam_pos_m[2]

    def flight_log_row(self) -> dict[str, float | None]:
        """The flight-log contract columns (CSV and .tlog notes)."""
        truth = self.truth_pos_m
        return {
            "t": self.t_s,
            "z_ref": self.z_ref_m,
            "vz_cmd": self.law_vz_m_s,
            "alt": self.y_r_m,
            "vz": self.y_i_m_s,
            "z_vision": self.z_vision_m,
            "roll": self.roll_rad,
            "pitch": self.pitch_rad,
            "x": self.slam_pos_m[0],
            "y": self.slam_pos_m[1],
            "truth_z": truth[2] if truth else None,
            "truth_vz": self.truth_vz_m_s,
            "delta_true": self.delta_true_m,
            "fault_flag": 1.0 if self.fault else 0.0,
            "j": self.j,
        }

    def report_row(self) -> dict[str, float | None]:
        """The CSV row plus the true x, y (what the report keeps in memory)."""
        truth = self.truth_pos_m
        return self.flight_log_row() | {
            "truth_x": truth[0] if truth else None,
            "truth_y": truth[1] if truth else None,
        }

    def signals(self) -> dict[str, float | None]:
        """The scalars shown in rerun."""
        truth = self.truth_pos_m
        return {
            "z_ref": self.z_ref_m,
            "y_r": self.y_r_m,
            "y_v": self.z_vision_m,
            "truth_z": truth[2] if truth else None,
            "J": self.j,
            "fault": 1.0 if self.fault else 0.0,
            "delta_hat": self.delta_hat_m,
            "delta_true": self.delta_true_m,
            "vz_cmd": self.law_vz_m_s,
        }


class OuterLoopStep:
    """Runs the altitude law (a controller plugin) with its detector, and the planar hold.

    ``hold_xy_yaw`` is the x, y [m] and yaw [rad] to hold in the SLAM frame. The x-y command is
    rotated into the heading frame with eq. (5.5) and yaw is commanded as a rate, so a yaw
    offset between the SLAM frame and the autopilot's frame cannot turn the command.

    ``y_i_from_vision``: y_i is the rate of the SLAM altitude over the frame times instead of
    the autopilot's vertical speed (``preflight.vertical_speed: vision``). A real autopilot's
    EKF fuses the faulty height into its vz as into its z, so with its vz the residual's rate
    term d/dt y_r - y_i (eq. 5.18) stays ~0; the SLAM altitude is fault-free.

    ``y_r_datum_offset_m``: the autopilot altitude's constant offset against the height the
    SLAM was scaled from (y_r - that height at the initialisation, ``gcs.app.slam_scale``),
    taken out of every y_r here, so no detector or law reads it as a fault. 0 until set.
    """

    def __init__(
        self,
        controller: OuterLoop,
        detector: Detector,
        planar: PlanarHold,
        y_i_from_vision: bool = False,
    ) -> None:
        self.controller = controller
        self.detector = detector
        self.planar = planar
        self.hold_xy_yaw: tuple[float, float, float] | None = None
        self.y_r_datum_offset_m = 0.0
        self._vision_rate = SampledRate() if y_i_from_vision else None

    def step(
        self,
        pose: SlamPose,
        ref: Reference,
        y_r: AltimeterSample,
        y_i_m_s: float,
        autopilot_yaw_rad: float,
        path: PathPoint = STAY,
        now_s: float | None = None,
    ) -> StepResult:
        """``y_r`` is the newest altimeter sample (its datum offset is taken out here, once),
        ``y_i_m_s`` the autopilot's vertical speed
        (unused with ``y_i_from_vision``); ``path`` moves the x-y hold point (offset
        and feed-forward velocity, SLAM frame); ``now_s`` is the vehicle time at which the
        command goes out (default: the frame's), so the laws and detectors see the vision
        sample as late as it is (``t_v_s`` = the frame time) and y_i, the latest telemetry, at
        about when it was sampled."""
        t_s = pose.t_s
        y_v = float(pose.pos_m[2])
        if self._vision_rate is not None:
            y_i_m_s = self._vision_rate.update(t_s, y_v)
        meas = AltitudeMeasurements(
            t_s=t_s if now_s is None else max(now_s, t_s),
            y_r_m=y_r.y_r_m - self.y_r_datum_offset_m,
            y_i_m_s=y_i_m_s,
            y_v_m=y_v,
            t_r_s=y_r.t_s,
            t_v_s=t_s,
        )
        detection = self.detector.update(meas)
        vz = self.controller.update(meas, ref, detection)
        slam_yaw = yaw_of(pose.q_body_to_world)
        if self.hold_xy_yaw is None:
            self.hold_xy_yaw = (float(pose.pos_m[0]), float(pose.pos_m[1]), slam_yaw)
        x0, y0, yaw0 = self.hold_xy_yaw
        (dx, dy), (ff_x, ff_y) = path.offset_xy_m, path.velocity_xy_m_s
        vx_w, vy_w, yaw_rate = self.planar.update(
            t_s, (x0 + dx, y0 + dy, yaw0), (float(pose.pos_m[0]), float(pose.pos_m[1]), slam_yaw)
        )
        vx_w, vy_w = vx_w + ff_x, vy_w + ff_y
        # heading-frame command, then back to the autopilot's world frame with its own yaw
        bx, by = world_to_heading_frame(vx_w, vy_w, slam_yaw)
        vx, vy = world_to_heading_frame(bx, by, -autopilot_yaw_rad)
        wish = VelocitySetpoint(vx, vy, vz, yaw_rate_rad_s=yaw_rate)
        return StepResult(meas, detection, wish, vz)
