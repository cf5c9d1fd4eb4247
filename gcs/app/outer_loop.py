"""One vision-rate step of the outer loop: SLAM pose -> measurements -> detector -> altitude law
-> x-y / yaw hold -> the wished velocity setpoint (the safety guard is applied by the caller).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.camera.model import quat_to_rotation
from gcs.control.planar_hold import STAY, PathPoint, PlanarHold, world_to_heading_frame
from gcs.link.api import VelocitySetpoint
from gcs.slam.slam import SlamPose
from plugins.base import AltitudeMeasurements, Detection, Detector, OuterLoop, Reference


def yaw_of(q_body_to_world: object) -> float:
    """Heading [rad] (ZYX yaw) of a body->world quaternion [w, x, y, z]."""
    r = quat_to_rotation(q_body_to_world)
    return math.atan2(r[1, 0], r[0, 0])


@dataclass(frozen=True, slots=True)
class StepResult:
    meas: AltitudeMeasurements
    detection: Detection
    wish: VelocitySetpoint
    vz_world_m_s: float


class OuterLoopStep:
    """Runs the altitude law (a controller plugin) with its detector, and the planar hold.

    ``hold_xy_yaw`` is the x, y [m] and yaw [rad] to hold in the SLAM frame. The x-y command is
    rotated into the heading frame with eq. (5.5) and yaw is commanded as a rate, so a yaw
    offset between the SLAM frame and the autopilot's frame cannot turn the command.
    """

    def __init__(self, controller: OuterLoop, detector: Detector, planar: PlanarHold) -> None:
        self.controller = controller
        self.detector = detector
        self.planar = planar
        self.hold_xy_yaw: tuple[float, float, float] | None = None

    def step(
        self,
        pose: SlamPose,
        ref: Reference,
        y_r: tuple[float, float],
        y_i_m_s: float,
        autopilot_yaw_rad: float,
        path: PathPoint = STAY,
        now_s: float | None = None,
    ) -> StepResult:
        """``y_r`` is (sample time [s], altitude [m]) of the newest altimeter sample; ``path``
        moves the x-y hold point (offset and feed-forward velocity, SLAM frame); ``now_s`` is
        the vehicle time at which the command goes out (default: the frame's), so the laws
        and detectors see the vision sample as late as it is (``t_v_s`` = the frame time)
        and y_i, the latest telemetry, at about when it was sampled."""
        t_s = pose.t_s
        meas = AltitudeMeasurements(
            t_s=t_s if now_s is None else max(now_s, t_s),
            y_r_m=y_r[1],
            y_i_m_s=y_i_m_s,
            y_v_m=float(pose.pos_m[2]),
            t_r_s=y_r[0],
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
