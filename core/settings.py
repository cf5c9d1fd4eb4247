"""The whole configuration: ``config.yaml`` loaded into validated, typed settings.

A wrong key, type or range raises :class:`ConfigError` whose message names the key path
and the allowed values. ``load_settings()`` with no argument reads the embedded default.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, ValidationError, model_validator

from core.mavlink.encodings import FRONT_CAMERA_COMPONENT, SLAM_CAMERA_COMPONENT
from core.vehicle_settings import (
    AltimeterSettings,
    AutopilotSettings,
    CameraSettings,
    ClockSettings,
    InnerLoopSettings,
    PluginChoice,
    Strict,
    VehicleSettings,
    WorldSettings,
)
from core.yaml_input import describe_validation, parse_yaml, read_yaml


class ConfigError(ValueError):
    """A configuration file that cannot be used; the message says which key and why."""


class LinkSettings(Strict):
    """The GCS side of the MAVLink link (mavsdk URL convention)."""

    url: str = "udpin://0.0.0.0:14540"
    backend: Literal["pymavlink", "mavsdk"] = "pymavlink"
    target_system: int = Field(1, ge=1, le=254)
    target_component: int = Field(1, ge=1, le=254)
    own_system: int = Field(
        246, ge=1, le=255, description="not 255: QGroundControl's (255/190); see docs"
    )
    own_component: int = Field(190, ge=1, le=255)
    heartbeat_timeout_s: float = Field(5.0, gt=0.0)
    signing_key_hex: str | None = None
    signing_key_file: str | None = Field(
        None,
        description="file holding the MAVLink 2 signing key (64 hex digits; read at connect, "
        "never logged or recorded); instead of signing_key_hex",
    )
    signing_setup: bool = Field(
        False,
        description="at connect, give the vehicle the key (SETUP_SIGNING, disarmed only), "
        "then expect its packets signed with it; False: the vehicle must have it already",
    )
    camera_components: list[int] = Field(
        default_factory=lambda: [SLAM_CAMERA_COMPONENT, FRONT_CAMERA_COMPONENT],
        description="components of the target system whose image-protocol messages are taken",
    )

    @model_validator(mode="after")
    def _one_key(self) -> LinkSettings:
        if self.signing_key_hex is not None and self.signing_key_file is not None:
            raise ValueError("give signing_key_hex or signing_key_file, not both")
        if self.signing_setup and self.signing_key_hex is None and self.signing_key_file is None:
            raise ValueError("signing_setup needs a key (signing_key_file)")
        return self


class SlamSettings(Strict):
    """Metric monocular SLAM (ORB + ground-plane initialisation, thesis 2.6.1)."""

    n_features: int = Field(300, ge=50, le=5000)
    track_width_px: int | None = Field(
        None,
        ge=64,
        description="track at a pyramid level: frames wider than this are halved (cv2.pyrDown) "
        "until they are not, and the SLAM's camera with them (e.g. 320 for a 640x480 camera: "
        "ORB at full VGA size costs twice the time and tracks worse); None: full size",
    )
    camera_file: str | None = Field(
        None,
        description="the SLAM's camera: an OpenCV or ROS camera_info YAML (frames must have its "
        "size), 'pinhole' for the ideal pinhole of the camera section, None: the camera section "
        "with its calibration_file",
    )
    init_altitude_m: float = Field(1.0, gt=0.1)
    scale_source: Literal["range_sensor", "altitude"] = Field(
        "range_sensor",
        description="the height the SLAM is scaled from at init_altitude_m: range_sensor = the "
        "downward DISTANCE_SENSOR (tilt-corrected) when usable, else the altitude y_r; "
        "altitude = always y_r (gcs.app.slam_scale)",
    )
    keyframe_translation_m: float = Field(0.15, gt=0.0)
    min_inliers: int = Field(25, ge=6)
    refine: bool = True  # local bundle adjustment after each keyframe (gcs.slam.refine)
    n_levels: int = Field(4, ge=1, le=12)
    scale_factor: float = Field(1.2, gt=1.0, le=2.0)
    fast_threshold: int = Field(12, ge=1, le=100)
    match_radius_px: float = Field(8.0, gt=0.0)
    reprojection_px: float = Field(2.0, gt=0.0)
    ransac_iterations: int = Field(50, ge=1)
    keyframe_inlier_ratio: float = Field(0.6, gt=0.0, lt=1.0)
    min_parallax_deg: float = Field(
        1.5,
        ge=0.0,
        description="rays of a triangulated point must meet at this angle; near 1 deg, noise "
        "decides which points pass, and the ones that pass are biased near",
    )
    refine_window: int = Field(5, ge=2)
    max_keyframes: int = Field(
        50,
        ge=12,
        description="the map's keyframe budget: beyond it the keyframe closest to another one "
        "(never the first, nor the newest refine/partner window) is forgotten and dead points "
        "dropped, so a long hover's memory stays flat",
    )
    tilt_prior_deg: float = Field(0.5, ge=0.0, description="IMU roll/pitch 1-sigma; 0 = off")


class SafetySettings(Strict):
    """Clamps and watchdogs applied after the controller plugin; a plugin cannot bypass them."""

    min_altitude_m: float = Field(0.15, ge=0.0)
    max_altitude_m: float = Field(3.0, gt=0.0)
    max_vz_m_s: float = Field(0.5, gt=0.0)
    max_vxy_m_s: float = Field(0.5, gt=0.0)
    setpoint_rate_hz: float = Field(20.0, ge=20.0, le=200.0)
    vision_timeout_s: float = Field(0.5, gt=0.0)
    link_timeout_s: float = Field(1.0, gt=0.0)
    land_timeout_s: float = Field(3.0, gt=0.0)

    @model_validator(mode="after")
    def _altitudes(self) -> SafetySettings:
        if self.max_altitude_m <= self.min_altitude_m:
            raise ValueError("max_altitude_m must be greater than min_altitude_m")
        return self


class PreflightSettings(Strict):
    """What ``gcs fly`` checks before it arms (see ``gcs/app/preflight.py``); vehicle seconds."""

    stream_window_s: float = Field(2.0, gt=0.0, description="stream rates measured over this")
    min_rate_hz: float = Field(2.0, gt=0.0, description="a stream slower than this is missing")
    min_stream_rate_fraction: float = Field(
        0.5,
        gt=0.0,
        le=1.0,
        description="a stream measured below this fraction of the rate asked for was lowered "
        "(a router, another GCS, a slow link): preflight refuses (stream_rate_action) when the "
        "control loop uses it, else warns; in flight it is asked for again",
    )
    stream_rate_action: Literal["refuse", "warn"] = Field(
        "refuse", description="what preflight does when a stream the control loop uses is low"
    )
    stream_hold_s: float = Field(
        24.0,
        ge=0.0,
        description="a vehicle at --url: the rates are watched this long after the request "
        "before arming (MAVProxy re-sends its --streamrate every 15 s); the watch measures "
        "every stream_window_s, in flight too",
    )
    health_timeout_s: float = Field(60.0, gt=0.0, description="wait this long for health")
    origin_wait_s: float = Field(
        15.0, ge=0.0, description="ArduPilot: wait this long for a GPS before setting the origin"
    )
    min_battery_percent: float = Field(20.0, ge=0.0, le=100.0)
    frame_window_s: float = Field(2.0, gt=0.0)
    min_frame_rate_fraction: float = Field(0.5, gt=0.0, le=1.0, description="of camera.rate_hz")
    max_ground_altitude_m: float = Field(0.3, gt=0.0, description="|y_r| on the ground")
    min_contrast: float = Field(8.0, gt=0.0, description="grey levels: the image has texture")
    vertical_speed: Literal["autopilot", "vision"] = Field(
        "autopilot",
        description="y_i: the autopilot's vertical speed, or the rate of the SLAM altitude "
        "(a real autopilot's EKF fuses the faulty height into its vz too)",
    )


class ScenarioSettings(Strict):
    """Reference trajectory of a hover-near-the-ground flight (thesis 5.2.3).

    ``name`` is a built-in scenario of ``gcs.scenarios`` (hover-ge, multi-controller,
    bebop-hover); the vision_* values are the in-process runner's vision altitude (Table 5.5:
    a variable ~15 Hz, period 1/15 s +- jitter, ~50 ms latency).
    """

    name: Literal["hover-ge", "multi-controller", "bebop-hover"] = "bebop-hover"
    start_altitude_m: float = Field(1.0, gt=0.0)
    reference_m: float = Field(0.48, gt=0.0)
    duration_s: float = Field(30.0, gt=0.0)
    outer_period_s: float = Field(0.05, gt=0.0)
    vision_noise_m: float = Field(0.003, ge=0.0)
    vision_delay_s: float = Field(0.05, ge=0.0)
    vision_period_s: float = Field(1.0 / 15.0, gt=0.0)
    vision_jitter_s: float = Field(0.02, ge=0.0)

    @model_validator(mode="after")
    def _jitter(self) -> ScenarioSettings:
        if self.vision_jitter_s >= self.vision_period_s:
            raise ValueError("vision_jitter_s must be smaller than vision_period_s")
        return self


class RerunSettings(Strict):
    """The flight recording (gcs.viz): where it goes, and how many received camera frames go
    into it (1 = every frame; 2 = every second one, halving its size; signals: every step)."""

    mode: Literal["off", "spawn", "connect", "file"] = "file"
    address: str | None = None
    camera_every_n: int = Field(1, ge=1, le=100)


class RecordSettings(Strict):
    """Where runs go, and where their camera frames are recorded: ``tlog`` = the image
    stream's packets inside the .tlog (as received, with parity and framing: ~1.7x the JPEG
    bytes); ``side_file`` = the
    processed frames' JPEGs in ``flight.mjpeg`` beside it, the .tlog pointing to each
    (gcs.record.frame_file); ``gcs replay`` is exact either way."""

    directory: str = "runs"
    images: Literal["tlog", "side_file"] = "tlog"


FRONT_CAMERA_DEFAULTS = CameraSettings(
    enabled=False, width_px=160, height_px=120, pitch_deg=-15.0, rate_hz=20.0
)
"""The optional second camera (MAVLink component 101): the forward view of the optical-flow
ground-effect detector (thesis 5.3), off unless a scenario needs it."""


class Settings(Strict):
    """Root of ``config.yaml``."""

    seed: int = Field(0, ge=0)
    vehicle: VehicleSettings = Field(default_factory=VehicleSettings)
    world: WorldSettings = Field(default_factory=WorldSettings)
    ground_effect: PluginChoice = Field(default_factory=lambda: PluginChoice(name="thesis"))
    effects: list[PluginChoice] = Field(default_factory=list)
    altimeter: AltimeterSettings = Field(default_factory=AltimeterSettings)
    inner_loop: InnerLoopSettings = Field(default_factory=InnerLoopSettings)
    camera: CameraSettings = Field(default_factory=CameraSettings)
    front_camera: CameraSettings = Field(default_factory=lambda: FRONT_CAMERA_DEFAULTS)
    autopilot: AutopilotSettings = Field(default_factory=AutopilotSettings)
    clock: ClockSettings = Field(default_factory=ClockSettings)
    link: LinkSettings = Field(default_factory=LinkSettings)
    slam: SlamSettings = Field(default_factory=SlamSettings)
    detector: PluginChoice = Field(default_factory=lambda: PluginChoice(name="residual"))
    controller: PluginChoice = Field(default_factory=lambda: PluginChoice(name="ftc1"))
    safety: SafetySettings = Field(default_factory=SafetySettings)
    preflight: PreflightSettings = Field(default_factory=PreflightSettings)
    scenario: ScenarioSettings = Field(default_factory=ScenarioSettings)
    rerun: RerunSettings = Field(default_factory=RerunSettings)
    record: RecordSettings = Field(default_factory=RecordSettings)

    def check_plugins(self) -> None:
        """Check every plugin name against its registry (raises ValueError naming the key)."""
        from plugins.controllers import CONTROLLERS
        from plugins.detectors import DETECTORS
        from plugins.effects import EFFECTS
        from plugins.faults import ALTIMETER_FAULTS
        from plugins.ground_effect import GROUND_EFFECTS

        self.ground_effect.check(GROUND_EFFECTS, "ground_effect")
        self.altimeter.fault.check(ALTIMETER_FAULTS, "altimeter.fault")
        self.detector.check(DETECTORS, "detector")
        self.controller.check(CONTROLLERS, "controller")
        for i, effect in enumerate(self.effects):
            effect.check(EFFECTS, f"effects[{i}]")


def _allowed_keys(model: type[Strict], loc: tuple[Any, ...]) -> str:
    """The keys allowed at the parent of ``loc`` (for 'unknown key' messages)."""
    cls: Any = model
    for part in loc[:-1]:
        field = cls.model_fields.get(str(part)) if hasattr(cls, "model_fields") else None
        if field is None or not hasattr(field.annotation, "model_fields"):
            return ""
        cls = field.annotation
    return ", ".join(cls.model_fields)


def parse_settings(data: Any, source: str = "<dict>") -> Settings:
    """Validate a mapping (already parsed YAML) into :class:`Settings`."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: the top level must be a mapping of sections")
    try:
        settings = Settings.model_validate(data)
        settings.check_plugins()
    except ValidationError as err:
        extra = []
        for e in err.errors():
            if e["type"] == "extra_forbidden":
                allowed = _allowed_keys(Settings, tuple(e["loc"]))
                if allowed:
                    key = ".".join(str(p) for p in e["loc"])
                    extra.append(f"  {key}: allowed keys here: {allowed}")
        raise ConfigError(
            f"{source}: invalid configuration\n{describe_validation(err)}"
            + ("\n" + "\n".join(extra) if extra else "")
        ) from None
    except ValueError as err:
        raise ConfigError(f"{source}: invalid configuration\n  {err}") from None
    return settings


def default_config_text() -> str:
    """The embedded default ``config.yaml`` (shipped inside the package)."""
    return resources.files("core").joinpath("data/config.yaml").read_text(encoding="utf-8")


def _layered(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    """``top`` over ``base``: sections (mappings) merge key by key, anything else replaces."""
    out = dict(base)
    for key, value in top.items():
        below = out.get(key)
        if isinstance(below, dict) and isinstance(value, dict):
            out[key] = _layered(below, value)
        else:
            out[key] = value
    return out


def load_settings(
    path: str | Path | None = None, overrides: dict[str, Any] | None = None
) -> Settings:
    """The embedded default with ``path`` on top (a file names only what it changes), then
    dotted ``overrides``, validated."""
    data = parse_yaml(default_config_text(), "config.yaml (embedded default)", ConfigError)
    if path is None:
        source = "config.yaml (embedded default)"
    else:
        source = str(path)
        mine = read_yaml(path, ConfigError, "configuration") or {}
        if not isinstance(mine, dict):
            raise ConfigError(f"{source}: the top level must be a mapping of sections")
        data = _layered(data, mine)
    for dotted, value in (overrides or {}).items():
        node = data
        *parents, leaf = dotted.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return parse_settings(data, source)
