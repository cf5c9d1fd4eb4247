"""The vehicle facade both backends implement, and the samples and errors it hands out.

Units and frames are in the names: world frame z up (x north, y west; see
``core/mavlink/frames.py``), body frame FLU, SI units, angles in rad. ``t_s`` is the GCS receive
time on the link's monotonic clock; ``vehicle_time_s`` is the vehicle's own timestamp (time
since boot) when the message has one.
"""

from __future__ import annotations

from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, Literal, Protocol, Self

from gcs.link.bus import MessageBus
from gcs.link.camera_discovery import VideoStreamInfo
from gcs.link.connection import LinkError, LinkStats
from gcs.link.images import ImageMessages
from gcs.link.modes import Autopilot
from gcs.link.sim_truth import SimTruth

Vec3 = tuple[float, float, float]
AltitudeSource = Literal["altitude", "local_position", "global_position", "distance_sensor"]
"""Where y_r comes from: ALTITUDE.altitude_local, -LOCAL_POSITION_NED.z,
GLOBAL_POSITION_INT.relative_alt, or a downward DISTANCE_SENSOR (the order a GCS prefers)."""
ALTITUDE_MESSAGES: dict[str, str] = {
    "altitude": "ALTITUDE",
    "local_position": "LOCAL_POSITION_NED",
    "global_position": "GLOBAL_POSITION_INT",
    "distance_sensor": "DISTANCE_SENSOR",
}
"""The MAVLink message of each altitude source, in order of preference."""


@dataclass(frozen=True, slots=True)
class Altitude:
    """The autopilot's altitude above its local origin [m, up] (thesis y_r)."""

    t_s: float
    vehicle_time_s: float | None
    altitude_m: float
    source: AltitudeSource


@dataclass(frozen=True, slots=True)
class LocalPosition:
    """The autopilot's position [m] and velocity [m/s] estimate, world z up."""

    t_s: float
    vehicle_time_s: float | None
    pos_m: Vec3
    vel_m_s: Vec3


@dataclass(frozen=True, slots=True)
class VerticalSpeed:
    """The autopilot's vertical speed [m/s, up] (thesis y_i)."""

    t_s: float
    vehicle_time_s: float | None
    vz_m_s: float


@dataclass(frozen=True, slots=True)
class Attitude:
    """ZYX Euler angles of body FLU in world z up [rad] and body rates [rad/s]."""

    t_s: float
    vehicle_time_s: float | None
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    rates_body_rad_s: Vec3


@dataclass(frozen=True, slots=True)
class Imu:
    """Specific force [m/s^2] and angular rate [rad/s] in body FLU (at rest accel z ~ +g)."""

    t_s: float
    vehicle_time_s: float | None
    accel_body_m_s2: Vec3
    gyro_body_rad_s: Vec3


@dataclass(frozen=True, slots=True)
class DistanceSensor:
    """A range reading [m] with the sensor's valid interval [m] and its signal quality
    (MAVLink's: 0 unknown, 1 invalid, 100 perfect)."""

    t_s: float
    vehicle_time_s: float | None
    distance_m: float
    min_distance_m: float
    max_distance_m: float
    signal_quality: int = 0


class LandedState(IntEnum):
    """MAV_LANDED_STATE."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKING_OFF = 3
    LANDING = 4


@dataclass(frozen=True, slots=True)
class StatusText:
    """A STATUSTEXT from the vehicle; severity is MAV_SEVERITY (0 emergency .. 7 debug)."""

    t_s: float
    severity: int
    text: str


@dataclass(frozen=True, slots=True)
class VehicleStatus:
    """From the target's HEARTBEAT: armed flag, neutral mode name (see ``modes.py``) and
    MAV_STATE (None where the backend does not expose it: mavsdk)."""

    t_s: float
    autopilot: Autopilot
    armed: bool
    mode: str
    system_status: int | None


@dataclass(frozen=True, slots=True)
class VelocitySetpoint:
    """Velocity target in the world frame [m/s, z up], with at most one of yaw rate [rad/s,
    counter-clockwise seen from above] and absolute yaw [rad]; neither means "keep heading"."""

    vx_m_s: float = 0.0
    vy_m_s: float = 0.0
    vz_m_s: float = 0.0
    yaw_rate_rad_s: float | None = None
    yaw_rad: float | None = None

    def __post_init__(self) -> None:
        if self.yaw_rate_rad_s is not None and self.yaw_rad is not None:
            raise ValueError("give yaw_rate_rad_s or yaw_rad, not both")


HOLD = VelocitySetpoint()


class CommandError(LinkError):
    """A vehicle command that did not succeed. ``result`` is the MAV_RESULT name (or the
    backend's result name), ``status_text`` the vehicle's STATUSTEXT that came with it."""

    def __init__(
        self, message: str, *, command: str, result: str | None, status_text: str | None
    ) -> None:
        super().__init__(message)
        self.command = command
        self.result = result
        self.status_text = status_text

    @classmethod
    def refused(cls, command: str, result: str, status_text: str | None) -> Self:
        """The vehicle's answer ``result`` to ``command``, quoting its STATUSTEXT (both
        backends word a refusal so)."""
        said = f"vehicle said: {status_text!r}" if status_text else "the vehicle sent no STATUSTEXT"
        return cls(
            f"{command} refused with {result} ({said})",
            command=command,
            result=result,
            status_text=status_text,
        )


class CommandDenied(CommandError):
    """The vehicle answered the command with a failure (DENIED, FAILED, UNSUPPORTED ...)."""


class CommandTimeout(CommandError, TimeoutError):
    """The vehicle did not acknowledge the command in time (after retries)."""


class OffboardError(LinkError):
    """Offboard control used while it is not active, or it could not start."""


class Telemetry(Protocol):
    def altitude(self, source: AltitudeSource = "altitude") -> AsyncIterator[Altitude]: ...
    def local_position(self) -> AsyncIterator[LocalPosition]: ...
    def vertical_speed(
        self, source: str = "LOCAL_POSITION_NED"
    ) -> AsyncIterator[VerticalSpeed]: ...
    def attitude(self) -> AsyncIterator[Attitude]: ...
    def imu(self) -> AsyncIterator[Imu]: ...
    def distance_sensor(self) -> AsyncIterator[DistanceSensor]: ...
    def landed_state(self) -> AsyncIterator[LandedState]: ...
    def status_text(self) -> AsyncIterator[StatusText]: ...
    def status(self) -> AsyncIterator[VehicleStatus]: ...


class Action(Protocol):
    async def arm(self) -> None: ...
    async def disarm(self) -> None: ...
    async def takeoff(self, altitude_m: float) -> None: ...
    async def land(self) -> None: ...
    async def set_mode(self, name: str) -> None: ...


class Setup(Protocol):
    """Preflight set-up: stream rates, one-shot messages, the EKF origin, parameter reads."""

    async def set_message_interval(self, name: str, rate_hz: float) -> None: ...
    async def request_message(self, name: str) -> None: ...
    def request_data_stream(self, name: str, rate_hz: float) -> bool: ...
    def set_gps_global_origin(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> None: ...
    async def get_param(self, name: str) -> float: ...


class Offboard(Protocol):
    @property
    def is_active(self) -> bool: ...
    async def start(self, initial: VelocitySetpoint = HOLD) -> None: ...
    async def set_velocity(self, setpoint: VelocitySetpoint) -> None: ...
    async def stop(self) -> None: ...
    async def halt(self) -> None: ...  # stop streaming without asking for a mode change


class Cameras(Protocol):
    """The MAVLink camera protocol's components of the vehicle and their video streams."""

    def announced(self) -> list[int]: ...
    async def video_stream(self, announce_wait_s: float = ...) -> VideoStreamInfo | None: ...


class Vehicle(Protocol):
    """What ``gcs/app`` flies: one facade per connected vehicle, whatever the backend."""

    @property
    def url(self) -> str: ...
    @property
    def autopilot(self) -> Autopilot: ...
    @property
    def telemetry(self) -> Telemetry: ...
    @property
    def action(self) -> Action: ...
    @property
    def offboard(self) -> Offboard: ...
    @property
    def setup(self) -> Setup: ...
    @property
    def cameras(self) -> Cameras: ...  # camera protocol discovery (--video discover)
    @property
    def truth(self) -> SimTruth: ...  # a simulator's SIM_STATE and ALT_DELTA
    @property
    def images(self) -> ImageMessages: ...  # the image protocol's messages
    @property
    def raw(self) -> MessageBus: ...  # received pymavlink messages from the target (bus.py)
    @property
    def stats(self) -> LinkStats: ...
    @property
    def raw_sender(self) -> Callable[[Any], object] | None: ...  # sends a pymavlink message to
    # the target on this link (simulator-only notes such as FRAME_ACK); None: the backend can't
    async def close(self) -> None: ...
