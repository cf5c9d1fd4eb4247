"""Typed, validated settings of the simulated vehicle (the ``vehicle`` ... ``autopilot`` sections
of ``config.yaml``). SI units; world frame z up. Unknown keys are rejected."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from core.mavlink.encodings import check_streamable, sensor_bits
from core.mavlink.frames import GeoPoint
from core.mavlink.signing import parse_key
from core.mavlink.urls import parse_url
from plugins.base import RotorGeometry
from plugins.registry import Registry


class Strict(BaseModel):
    """Base of every settings section: unknown keys are errors; assignments are validated."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False)


class PluginChoice(Strict):
    """A plugin picked by registry name with its keyword parameters."""

    name: str
    params: dict[str, Any] = Field(default_factory=dict)

    def check(self, registry: Registry[Any], where: str) -> None:
        """Raise ValueError naming ``where`` and the allowed names if ``name`` is not registered."""
        if self.name not in registry:
            raise ValueError(
                f"{where}.name: unknown {registry.kind} {self.name!r}; "
                f"allowed: {', '.join(registry.names())}"
            )


class VehicleSettings(Strict):
    """The airframe: the one description of the vehicle, used by the SITL, the lock-step
    scenarios (:class:`gcs.scenarios.Scenario`) and the diagnoser
    (:class:`simgap.vehicle.VehicleDescription`). SI units. Defaults: Parrot Bebop 2 (0.5 kg,
    6-inch props, r = 0.0762 m). Immutable: change it with ``model_copy(update=...)``."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field("bebop-2", min_length=1, description="what the airframe is, in reports")
    dynamics: Literal["rigid_body", "reduced_z"] = "rigid_body"
    mass_kg: float = Field(0.5, gt=0.0, le=50.0)
    arm_length_m: float = Field(0.12, gt=0.0, le=2.0)
    rotor_radius_m: float = Field(0.0762, gt=0.0, le=1.0)
    n_rotors: int = Field(4, ge=1, le=12, description="the SITL flies an X quad: 4")
    inertia_kg_m2: tuple[float, float, float] = (2.2e-3, 2.2e-3, 4.0e-3)
    thrust_to_weight: float = Field(2.5, gt=1.0, le=10.0)
    torque_to_thrust_m: float = Field(0.016, ge=0.0, le=0.2)
    motor_time_constant_s: float = Field(0.02, ge=0.0, le=1.0)
    gravity_m_s2: float = Field(9.81, gt=0.0)
    rest_height_m: float = Field(
        0.05, ge=0.0, le=1.0, description="centre of mass and rotor hubs above ground when landed"
    )
    imu_accel_noise_m_s2: float = Field(0.05, ge=0.0, le=10.0)
    imu_gyro_noise_rad_s: float = Field(0.002, ge=0.0, le=1.0)
    baro_noise_pa: float = Field(1.0, ge=0.0, le=1000.0)

    @property
    def geometry(self) -> RotorGeometry:
        """Rotor radius, arm and rotor count, as the ground-effect and effect plugins take them."""
        return RotorGeometry(self.rotor_radius_m, self.arm_length_m, self.n_rotors)

    @property
    def weight_n(self) -> float:
        """m g [N]."""
        return self.mass_kg * self.gravity_m_s2

    @property
    def max_thrust_n(self) -> float:
        """Collective thrust at full command: thrust_to_weight x m g [N]."""
        return self.thrust_to_weight * self.mass_kg * self.gravity_m_s2


class BoxSettings(Strict):
    """An axis-aligned box (a table) on the floor, in world metres."""

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float
    height_m: float = Field(gt=0.0, le=10.0)

    @field_validator("x_max_m", "y_max_m")
    @classmethod
    def _max_above_min(cls, v: float, info: Any) -> float:
        low = info.field_name.replace("_max_", "_min_")
        if low in info.data and v <= info.data[low]:
            raise ValueError(f"{info.field_name} must be greater than {low}")
        return v


class WorldSettings(Strict):
    """Floor (z = 0), optional boxes and ceiling; floor texture for the camera."""

    boxes: list[BoxSettings] = Field(default_factory=list)
    ceiling_m: float | None = Field(None, gt=0.0)
    floor_texture: str = "procedural"
    texture_size_m: float = Field(8.0, gt=0.0)
    texture_px_per_m: float = Field(200.0, gt=1.0)


class AltimeterSettings(Strict):
    """Barometer + downward range fusion published every ``period_s`` (0.2 s on the Bebop 2)."""

    period_s: float = Field(0.2, gt=0.0, le=5.0)
    noise_m: float = Field(0.002, ge=0.0, le=1.0)
    range_weight: float = Field(0.9, ge=0.0, le=1.0)
    fault: PluginChoice = Field(default_factory=lambda: PluginChoice(name="stochastic_ge"))


class InnerLoopSettings(Strict):
    """Autopilot inner loops. Vertical velocity PI on the altimeter (thesis eq. 5.23) at rate_hz."""

    rate_hz: float = Field(100.0, gt=0.0, le=2000.0)
    kp_vz: float = Field(10.0, gt=0.0)
    ki_vz: float = Field(10.0, ge=0.0)
    max_vz_m_s: float = Field(1.0, gt=0.0)
    max_vxy_m_s: float = Field(1.0, gt=0.0)
    max_tilt_deg: float = Field(25.0, gt=0.0, le=60.0)
    kp_vxy: float = Field(2.0, gt=0.0)
    ki_vxy: float = Field(0.5, ge=0.0)
    kp_att: float = Field(8.0, gt=0.0)
    kp_rate: float = Field(0.15, gt=0.0)
    max_yaw_rate_deg_s: float = Field(90.0, gt=0.0)
    attitude_rate_hz: float = Field(
        500.0, gt=0.0, le=2000.0, description="attitude + rate loops and IMU sampling"
    )
    kp_yaw_rate: float = Field(0.1, gt=0.0, description="yaw rate P gain [N m / (rad/s)]")
    flow_pos_noise_m: float = Field(0.005, ge=0.0, le=1.0, description="xy estimate noise")
    flow_vel_noise_m_s: float = Field(0.01, ge=0.0, le=1.0, description="vxy estimate noise")


class CameraSettings(Strict):
    """Downward-pitched pinhole camera (thesis: -83 deg from the horizon)."""

    enabled: bool = True
    width_px: int = Field(320, ge=32, le=1920)
    height_px: int = Field(240, ge=24, le=1080)
    hfov_deg: float = Field(70.0, gt=10.0, lt=170.0)
    pitch_deg: float = Field(-83.0, ge=-90.0, le=0.0)
    roll_deg: float = Field(0.0, ge=-180.0, le=180.0, description="about the optical axis")
    yaw_deg: float = Field(0.0, ge=-180.0, le=180.0, description="about the body z axis")
    calibration_file: str | None = Field(
        None,
        description="lens intrinsics and distortion: OpenCV or ROS camera_info YAML "
        "(the simulator renders through it; the SLAM uses it unless slam.camera_file is set)",
    )
    rate_hz: float = Field(15.0, gt=0.0, le=60.0)
    jpeg_quality: int = Field(70, ge=10, le=100)
    noise_std: float = Field(2.0, ge=0.0, le=50.0)
    motion_blur: bool = False
    color: Literal["gray", "bgr"] = "gray"
    exposure_s: float = Field(0.01, gt=0.0, le=0.2, description="motion-blur exposure time")
    offset_body_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    fec_parity_fraction: float = Field(
        0.5,
        ge=0.0,
        le=1.0,
        description="parity chunks per data chunk of each frame (0 = off: the plain protocol)",
    )
    header_copies: int = Field(
        3,
        ge=1,
        le=8,
        description="each frame's CAMERA_TRIGGER + DATA_TRANSMISSION_HANDSHAKE sent this often",
    )
    rtp_url: str | None = Field(
        None,
        pattern=r"^udp://[^:]*:\d{1,5}$",
        description="also send the frames as RTP H.264 to udp://HOST:PORT (extra 'video')",
    )
    rtp_bitrate_bps: int = Field(1_500_000, ge=50_000, le=50_000_000)
    mavlink_images: bool = Field(
        True, description="send the frames in the MAVLink image protocol (off: RTP only)"
    )


class FailsafeSettings(Strict):
    """Named after the firmware parameters they model."""

    com_of_loss_t_s: float = Field(1.0, gt=0.0, le=60.0, description="PX4 COM_OF_LOSS_T")
    hold_before_land_s: float = Field(2.0, ge=0.0, le=60.0)
    guid_timeout_s: float = Field(3.0, gt=0.0, le=60.0, description="ArduPilot GUID_TIMEOUT")
    offboard_loss_action: Literal["land", "hold"] = Field(
        "land", description="PX4 COM_OBL_RC_ACT (4 = Land, 5 = Hold) after hold_before_land_s"
    )
    disarm_after_land_s: float = Field(2.0, ge=0.0, le=60.0, description="PX4 COM_DISARM_LAND")
    disarm_preflight_s: float = Field(
        10.0, ge=0.0, le=600.0, description="PX4 COM_DISARM_PRFLT / ArduPilot DISARM_DELAY"
    )


class AutopilotSettings(Strict):
    """How the SITL presents itself on MAVLink."""

    personality: Literal["px4", "ardupilot"] = "px4"
    system_id: int = Field(1, ge=1, le=254)
    component_id: int = Field(1, ge=1, le=254)
    urls: list[str] = Field(
        default_factory=lambda: ["udpout://127.0.0.1:14540", "udpout://127.0.0.1:14550"]
    )
    failsafe: FailsafeSettings = Field(default_factory=FailsafeSettings)
    signing_key_hex: str | None = Field(
        None, description="MAVLink 2 signing key (64 hex digits): sign all, accept only signed"
    )
    unhealthy_sensors: list[str] = Field(
        default_factory=list,
        description="MAV_SYS_STATUS_SENSOR names (e.g. ABSOLUTE_PRESSURE) reported unhealthy "
        "in SYS_STATUS; arming is then refused, as by a real pre-arm check",
    )
    takeoff_altitude_m: float = Field(1.0, gt=0.1, le=100.0)
    takeoff_speed_m_s: float = Field(0.5, gt=0.0, le=10.0, description="PX4 MPC_TKO_SPEED")
    land_speed_m_s: float = Field(0.4, gt=0.0, le=5.0, description="PX4 MPC_LAND_SPEED")
    home_lat_deg: float = Field(47.397742, ge=-90.0, le=90.0)
    home_lon_deg: float = Field(8.545594, ge=-180.0, le=180.0)
    home_alt_amsl_m: float = Field(488.0, ge=-500.0, le=9000.0)
    stream_rates_hz: dict[str, float] = Field(
        default_factory=lambda: {
            "HEARTBEAT": 1.0,
            "SYS_STATUS": 1.0,
            "ATTITUDE": 50.0,
            "LOCAL_POSITION_NED": 30.0,
            "ALTITUDE": 10.0,
            "DISTANCE_SENSOR": 10.0,
            "SCALED_PRESSURE": 10.0,
            "HIGHRES_IMU": 50.0,
            "EXTENDED_SYS_STATE": 2.0,
            "HOME_POSITION": 0.5,
            "SIM_STATE": 30.0,
            "NAMED_VALUE_FLOAT": 30.0,
        },
        description="simulation-time rates; a client changes them with SET_MESSAGE_INTERVAL",
    )

    @property
    def home(self) -> GeoPoint:
        """``home_*`` as a point: the simulator's home, the origin of its world (z up from the
        floor): the built-in SITL's and the firmware physics' (``sitl --ardupilot-json --home``)."""
        return GeoPoint(self.home_lat_deg, self.home_lon_deg, self.home_alt_amsl_m)

    @field_validator("stream_rates_hz")
    @classmethod
    def _stream_rates(cls, v: dict[str, float]) -> dict[str, float]:
        check_streamable(v)  # raises ValueError naming the message that cannot be streamed
        if any(rate < 0.0 for rate in v.values()):
            raise ValueError("stream rates must be >= 0 (0 = off)")
        return v

    @field_validator("unhealthy_sensors")
    @classmethod
    def _sensors(cls, v: list[str]) -> list[str]:
        sensor_bits(v)  # raises ValueError naming the unknown sensor
        return v

    @field_validator("signing_key_hex")
    @classmethod
    def _signing_key(cls, v: str | None) -> str | None:
        if v is not None:
            parse_key(v, "autopilot.signing_key_hex")  # raises ValueError saying why
        return v

    @field_validator("urls")
    @classmethod
    def _urls(cls, v: list[str]) -> list[str]:
        for url in v:
            parse_url(url)  # raises ValueError saying which URL and why
        return v


class ClockSettings(Strict):
    """Real time (optionally sped up) or lock-step. All timestamps are simulation time."""

    mode: Literal["realtime", "lockstep"] = "realtime"
    speed_factor: float = Field(1.0, gt=0.0, le=100.0)
    physics_dt_s: float = Field(0.001, gt=0.0, le=0.01)
    gcs_latency_s: float | None = Field(
        None,
        gt=0.0,
        le=1.0,
        description="real time, built-in SITL and ground station only: the simulation waits "
        "this long (simulation time) after each downward camera frame for the ground station's "
        "FRAME_ACK of it, so a loaded machine slows the simulation down instead of delaying "
        "the commands (sitl.pacing); None: off, as with a real vehicle",
    )
