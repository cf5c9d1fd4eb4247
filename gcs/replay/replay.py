"""Replay a ``gcs fly`` .tlog: the recorded frames and telemetry through SLAM, the detector, the
controller and the safety guard again, in the recorded order, without a vehicle.

The .tlog holds every image-protocol packet and telemetry message the GCS received, every
setpoint it sent, and for each camera frame the mission processed a ``FRAME_IN`` note naming
the frame and the telemetry samples it was processed with, written right after the setpoint
that frame gave (``gcs.record.tlog_notes``; frames of a video source are recorded there too,
as JPEG). The replay processes exactly those frames with exactly those inputs, so with the
flight's own controller it reproduces the recorded setpoints (compared after the float32
rounding of the recorded SET_POSITION_TARGET_LOCAL_NED; exactly for MAVLink image frames,
approximately for the JPEG-recorded frames of a video source). With another controller or
detector it is open loop: the vehicle's motion (and so the height error) is the recorded one,
while the commands, the detection and their scores are the new law's.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from core.settings import Settings
from gcs.app.flight_data import FlightLog, Plan, slam_camera_components
from gcs.app.fly import flight_slam
from gcs.app.live_state import Truth
from gcs.app.slam_scale import scale_height
from gcs.app.step_recorder import StepRecorder
from gcs.app.vision_step import Telemetry, VisionStep
from gcs.control.outer_loop import AltimeterSample, OuterLoopStep
from gcs.frames.frame import Frame
from gcs.frames.reassembler import FrameReassembler
from gcs.link.api import Attitude, LandedState, VelocitySetpoint
from gcs.link.connection import IMAGE_MESSAGES
from gcs.link.messages import landed_state, setpoint_of_target
from gcs.link.sim_truth import alt_delta, sim_state
from gcs.record.flight_log import FlightLogWriter
from gcs.record.frame_file import FrameFileReader
from gcs.record.tlog_notes import FRAME_FIELDS, FRAME_JPEG_NOTE, FRAME_NOTE, NOTES_COMPONENT
from gcs.replay.telemetry_history import TelemetryHistory
from gcs.replay.truth import TruthTrack

FRAMES_KEPT = 16  # complete frames kept until their FRAME_IN note (the note follows quickly)


class ReplayError(RuntimeError):
    """The .tlog cannot be replayed (the message says why)."""


def _name(raw: str | bytes) -> str:
    text = raw.decode(errors="replace") if isinstance(raw, bytes) else raw
    return text.rstrip("\x00")


def as_sent(sp: VelocitySetpoint) -> np.ndarray:
    """A command as the link puts it on the wire: float32 vx, vy, vz, yaw rate [m/s, rad/s]."""
    yaw_rate = sp.yaw_rate_rad_s if sp.yaw_rate_rad_s is not None else 0.0
    return np.array([sp.vx_m_s, sp.vy_m_s, sp.vz_m_s, yaw_rate], dtype=np.float32)


@dataclass
class SetpointMatch:
    """Replayed commands against the setpoints the flight sent after the same frames."""

    compared: int = 0
    max_abs_diff: float = 0.0  # [m/s or rad/s], after float32 rounding of the replayed one
    differing: int = 0  # steps whose command differs from the recorded one by > tolerance
    tolerance: float = 0.0

    def add(self, replayed: VelocitySetpoint, recorded: VelocitySetpoint) -> None:
        diff = float(np.max(np.abs(as_sent(replayed) - as_sent(recorded))))
        self.compared += 1
        self.max_abs_diff = max(self.max_abs_diff, diff)
        self.differing += diff > self.tolerance


@dataclass
class ReplayIds:
    """Who is who in the .tlog: the vehicle, its SLAM camera components and the GCS."""

    vehicle: tuple[int, int]
    cameras: frozenset[tuple[int, int]]
    gcs_link: tuple[int, int]
    gcs_notes: tuple[int, int]

    @classmethod
    def from_settings(cls, s: Settings) -> ReplayIds:
        link = s.link
        return cls(
            vehicle=(link.target_system, link.target_component),
            cameras=frozenset((link.target_system, c) for c in slam_camera_components(s)),
            gcs_link=(link.own_system, link.own_component),
            gcs_notes=(link.own_system, NOTES_COMPONENT),
        )


@dataclass
class FlightReplay:
    """Feeds the messages of a .tlog (:meth:`feed`, in file order) through the outer loop."""

    settings: Settings
    plan: Plan
    outer: OuterLoopStep
    ids: ReplayIds
    csv: FlightLogWriter
    truth: TruthTrack | None = None  # None: the simulator's SIM_STATE in the .tlog
    tolerance: float = 1e-6
    log: FlightLog = field(default_factory=FlightLog)
    match: SetpointMatch = field(default_factory=SetpointMatch)
    unmatched_inputs: int = 0  # FRAME_IN notes naming a sample or frame not in the .tlog
    notes: int = 0
    recorded_video_frames: int = 0  # frames of a video source, recorded as JPEG by the GCS
    frame_file: FrameFileReader | None = None  # record.images: side_file (flight.mjpeg)
    side_file_frames: int = 0  # frames read from it through FRAME_JPG notes

    def __post_init__(self) -> None:
        self.slam = flight_slam(self.settings)
        self.vision = VisionStep(self.plan, self.slam, self.outer, self.settings.safety, self.log)
        self.recorder = StepRecorder(self.csv, self.log)
        self.telemetry = TelemetryHistory()
        self.reassemblers: dict[tuple[int, int], FrameReassembler] = {}  # one per sender
        self.frames: deque[Frame] = deque(maxlen=FRAMES_KEPT)
        self.match.tolerance = self.tolerance
        if self.truth is not None:
            self.log.truth_source = self.truth.label
        self._truth: Truth | None = None
        self._delta_m: float | None = None
        self._sent: VelocitySetpoint | None = None  # the last setpoint since the last note

    # ---- input ----------------------------------------------------------------------------
    def feed(self, msg: Any) -> None:
        kind = msg.get_type()
        sender = (msg.get_srcSystem(), msg.get_srcComponent())
        if kind in IMAGE_MESSAGES and (sender in self.ids.cameras or sender == self.ids.gcs_notes):
            frame = self.reassemblers.setdefault(sender, FrameReassembler()).feed(msg)
            if frame is not None:
                self.frames.append(frame)
                self.recorded_video_frames += sender == self.ids.gcs_notes
        elif sender == self.ids.gcs_notes:
            if kind == "DEBUG_FLOAT_ARRAY" and _name(msg.name) == FRAME_NOTE:
                self.notes += 1
                self._on_frame_note(msg)
            elif kind == "DEBUG_FLOAT_ARRAY" and _name(msg.name) == FRAME_JPEG_NOTE:
                self._on_frame_jpeg(msg)
        elif sender == self.ids.gcs_link:
            if kind == "SET_POSITION_TARGET_LOCAL_NED":
                self._sent = setpoint_of_target(msg)
        elif sender == self.ids.vehicle:
            self.telemetry.add(msg)
            self._on_vehicle(kind, msg)
        elif sender[0] == self.ids.vehicle[0]:  # a companion (camera) may send the truth
            self._on_vehicle(kind, msg)

    def _on_vehicle(self, kind: str, msg: Any) -> None:
        if kind == "SIM_STATE":  # against the simulator's home, as gcs fly took it
            self._truth = Truth.of_sim_state(sim_state(msg, self.settings.autopilot.home), math.nan)
        elif kind == "NAMED_VALUE_FLOAT" and (delta_m := alt_delta(msg)) is not None:
            self._delta_m = delta_m
        elif kind == "EXTENDED_SYS_STATE" and self.log.init_time_s is not None:
            self.log.landed = landed_state(msg) is LandedState.ON_GROUND

    def _on_frame_jpeg(self, note: Any) -> None:
        """A frame in the side file: read it from where the note points."""
        if self.frame_file is None:
            self.unmatched_inputs += 1
            return
        offset = int(note.data[0]) * 65536 + int(note.data[1])
        t_s = int(note.time_usec) * 1e-6
        self.frames.append(
            self.frame_file.frame(t_s, int(note.array_id), offset, int(note.data[2]))
        )
        self.side_file_frames += 1

    # ---- one frame ------------------------------------------------------------------------
    def _frame(self, t_us: int) -> Frame | None:
        for frame in self.frames:
            if round(frame.t_s * 1e6) == t_us:
                return frame
        return None

    def _on_frame_note(self, note: Any) -> None:
        frame = self._frame(int(note.time_usec))
        if frame is None:
            self.unmatched_inputs += 1
            return
        t = frame.t_s
        alt_t, vz_t, att_t, now, link_t, range_t = (
            t + float(v) for v in note.data[: len(FRAME_FIELDS)]
        )
        alt = self.telemetry.altitude(alt_t)
        vz = self.telemetry.vertical_speed(vz_t)
        att = self.telemetry.attitude(att_t)
        named = [math.isfinite(v) for v in (alt_t, vz_t, att_t)]
        if named != [alt is not None, vz is not None, att is not None]:
            self.unmatched_inputs += 1
        # the history stamps a sample's receive time t_s with its sample time (exact, not float32)
        altitude = None if alt is None else AltimeterSample(alt.t_s, alt.altitude_m)
        if self.log.init_time_s is None:
            self._sent = None  # the offboard stream's hold, not a frame's command
            if alt is None or altitude is None or att is None:
                return
            # the range sample the flight's scale came from (None: it took the altitude)
            rng = self.telemetry.distance_sensor(range_t) if math.isfinite(range_t) else None
            if math.isfinite(range_t) and rng is None:
                self.unmatched_inputs += 1
            height = scale_height(altitude, alt.source, rng, att)
            if (text := self.vision.initialise(frame, height, att)) is not None:
                self.log.events.append(f"t={t:.2f} s: {text}")
            return
        guard_now = now if math.isfinite(now) else t
        link = link_t if math.isfinite(link_t) else None
        vz_m_s = vz.vz_m_s if vz is not None else None
        self._control_step(frame, altitude, vz_m_s, att, guard_now, link)

    def _control_step(
        self,
        frame: Frame,
        altitude: AltimeterSample | None,
        vz: float | None,
        att: Attitude | None,
        guard_now_s: float,
        link_rx_s: float | None,
    ) -> None:
        """The flight's :class:`VisionStep` on one frame, with its recorded inputs and times."""
        outcome = self.vision.step(frame, Telemetry(altitude, vz, att, link_rx_s), guard_now_s)
        if outcome.main_phase_started:
            self.log.events.append(f"t={frame.t_s:.2f} s: {self.plan.main_phase}")
        for error in (outcome.error, self.vision.update_map()):  # as the flight, after its send
            if error is not None and error.first:
                self.log.events.append(f"t={frame.t_s:.2f} s: {error.describe()}")
        sent, self._sent = self._sent, None
        if sent is not None:  # the setpoint the flight sent for this frame, just before the note
            self.match.add(outcome.guarded.command, sent)
        truth = self._truth if self.truth is None else self.truth.at(frame.t_s)
        rec = outcome.record(math.nan, truth, self._delta_m)
        if rec is not None:
            self.recorder.record(rec)
