"""ArduPilot Copter personality, modelled on ArduCopter's modes and parameters.

- HEARTBEAT: autopilot MAV_AUTOPILOT_ARDUPILOTMEGA, custom_mode = ArduCopter's mode number
  (STABILIZE 0, ALT_HOLD 2, GUIDED 4, LOITER 5, RTL 6, LAND 9, POSHOLD 16, BRAKE 17, ...).
- Arming is allowed in STABILIZE, ALT_HOLD, GUIDED, LOITER and POSHOLD (not in LAND).
- GUIDED: MAV_CMD_NAV_TAKEOFF (param7 = altitude above home) climbs and holds; velocity targets
  (SET_POSITION_TARGET_LOCAL_NED) are obeyed once flying and expire after GUID_TIMEOUT
  seconds, after which the vehicle brakes to a stop and holds there, as ArduCopter does.
- Streams as ArduCopter 4.7 has them: no ALTITUDE message (``mavlink_id_to_ap_message_id`` in
  GCS_Common.cpp has none; SET_MESSAGE_INTERVAL for it is DENIED with the firmware's STATUSTEXT),
  GLOBAL_POSITION_INT and EKF_STATUS_REPORT on request, and REQUEST_DATA_STREAM groups as in
  GCS_MAVLink_Parameters.cpp (the messages of each group that this simulator has).
- LAND descends at LAND_SPEED and disarms after touchdown. Without a pilot the other supported
  modes hold position (sticks centred); unsupported modes are refused with a STATUSTEXT.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

from pymavlink.dialects.v20 import common as mav

from core.mavlink.encodings import CopterMode, number_name
from sitl.mavlink.flight import Behaviour, Event, VelocityTarget
from sitl.mavlink.params import Encoding, Param
from sitl.mavlink.personality import (
    ACCEPTED,
    Notify,
    Outcome,
    Personality,
    StatusBits,
    denied,
    failed,
)

SUPPORTED = frozenset(
    {
        CopterMode.STABILIZE,
        CopterMode.ALT_HOLD,
        CopterMode.GUIDED,
        CopterMode.LOITER,
        CopterMode.LAND,
        CopterMode.POSHOLD,
        CopterMode.BRAKE,
    }
)
ARMABLE = frozenset(
    {
        CopterMode.STABILIZE,
        CopterMode.ALT_HOLD,
        CopterMode.GUIDED,
        CopterMode.LOITER,
        CopterMode.POSHOLD,
    }
)
ARMING_CHECK_ALL = 1
"""ARMING_CHECK's default: bit 0, every check (``libraries/AP_Arming/AP_Arming.cpp``)."""
GUIDED_FLAG_MODES = frozenset(
    {CopterMode.GUIDED, CopterMode.LOITER, CopterMode.POSHOLD, CopterMode.BRAKE}
)
"""Modes for which ArduCopter sets MAV_MODE_FLAG_GUIDED_ENABLED."""


class ArduCopter(Personality):
    """ArduPilot Copter on MAVLink."""

    name: ClassVar[str] = "ardupilot"
    autopilot_type: ClassVar[int] = mav.MAV_AUTOPILOT_ARDUPILOTMEGA
    param_encoding: ClassVar[Encoding] = "c_cast"
    unpublished: ClassVar[frozenset[str]] = frozenset({"ALTITUDE"})
    unknown_interval: ClassVar[Outcome] = Outcome(mav.MAV_RESULT_DENIED)
    data_stream_groups: ClassVar[dict[int, tuple[str, ...]]] = {
        mav.MAV_DATA_STREAM_RAW_SENSORS: ("SCALED_PRESSURE",),
        mav.MAV_DATA_STREAM_EXTENDED_STATUS: ("SYS_STATUS", "GPS_RAW_INT"),
        mav.MAV_DATA_STREAM_POSITION: ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"),
        mav.MAV_DATA_STREAM_EXTRA1: ("ATTITUDE",),
        mav.MAV_DATA_STREAM_EXTRA3: ("DISTANCE_SENSOR", "EKF_STATUS_REPORT"),
    }
    takes_setup_signing: ClassVar[bool] = True

    def __init__(self, settings: Any, vehicle: Any, notify: Notify) -> None:
        super().__init__(settings, vehicle, notify)
        self.mode: int = CopterMode.STABILIZE
        self.arming_check = ARMING_CHECK_ALL

    @property
    def mode_name(self) -> str:
        return number_name(CopterMode, self.mode) or f"MODE_{self.mode}"

    def heartbeat_modes(self) -> tuple[int, int]:
        base = (
            mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
            | mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        )
        if self.mode in GUIDED_FLAG_MODES:
            base |= mav.MAV_MODE_FLAG_GUIDED_ENABLED
        if self.vehicle.armed:
            base |= mav.MAV_MODE_FLAG_SAFETY_ARMED
        return base, self.mode

    def _enter(self, mode: int) -> None:
        self.mode = mode
        if mode == CopterMode.LAND:
            self.director.land()
        else:
            self.director.hold()

    def request_mode(
        self, now_s: float, base_mode: int, custom_mode: int, sub_mode: int
    ) -> Outcome:
        if not int(base_mode) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return denied("Mode change needs MAV_MODE_FLAG_CUSTOM_MODE_ENABLED")
        mode = int(custom_mode)
        if mode not in SUPPORTED:
            name = number_name(CopterMode, mode) or str(mode)
            return denied(f"Mode change to {name} failed: not available in this simulator")
        if mode != self.mode:
            self._enter(mode)
        return ACCEPTED

    def takeoff(self, now_s: float, altitude_param: float) -> Outcome:
        """Refusals are MAV_RESULT_FAILED as ArduCopter's ``handle_MAV_CMD_NAV_TAKEOFF`` answers
        a failed ``do_user_takeoff`` (the firmware sends no reason; this simulator does). param7
        is above home (``ModeGuided::do_user_takeoff_start``, ArduCopter/mode_guided.cpp), and
        home is where the vehicle armed (``AP_Arming_Copter::arm``: set_home_to_current_location):
        on the ground, its altitude now."""
        v = self.vehicle
        if self.mode != CopterMode.GUIDED:
            return failed("Takeoff denied: not in GUIDED mode")
        if not v.armed:
            return failed("Takeoff denied: motors not armed")
        if not v.on_ground:
            return failed("Takeoff denied: already flying")
        if not math.isfinite(altitude_param) or altitude_param < self.limits.takeoff_acceptance_m:
            return failed("Takeoff denied: altitude (param7) must be above 0.1 m")
        self.director.takeoff(float(v.estimate.pos_m[2]) + altitude_param)
        return ACCEPTED

    def land(self, now_s: float) -> Outcome:
        self._enter(CopterMode.LAND)
        return ACCEPTED

    def on_setpoint(self, target: VelocityTarget) -> Outcome:
        if self.mode != CopterMode.GUIDED:
            return denied(f"Velocity target ignored: mode {self.mode_name}, not GUIDED")
        if self.vehicle.on_ground or self.director.behaviour is Behaviour.TAKEOFF:
            return denied("Velocity target ignored: take off first")
        self.setpoints.record(target)
        self.director.follow(target)
        return ACCEPTED

    def arming_refusal(self) -> str | None:
        if self.mode not in ARMABLE:
            return f"Arm: Mode not armable ({self.mode_name})"
        return None

    def _on_event(self, now_s: float, event: Event) -> None:
        if event is Event.TAKEOFF_COMPLETE:
            self.notify(mav.MAV_SEVERITY_INFO, "Takeoff complete")
        elif event is Event.TOUCHDOWN:
            self.notify(mav.MAV_SEVERITY_INFO, "Land complete")

    def _on_disarmed(self) -> None:
        """ArduCopter keeps its mode (LAND stays LAND: switch to GUIDED to fly again)."""
        return

    def _update_mode(self, now_s: float) -> None:
        if (
            self.mode == CopterMode.GUIDED
            and self.director.behaviour is Behaviour.VELOCITY
            and self.setpoints.latest is not None
            and self.setpoints.age_s(now_s) > self.failsafe.guid_timeout_s
        ):
            self.director.hold()  # brake to a stop and hold there
            self.notify(
                mav.MAV_SEVERITY_INFO,
                f"Guided: no target for {self.failsafe.guid_timeout_s:g} s, stopping",
            )

    def prearm_checks_enabled(self) -> bool:
        return self.arming_check != 0

    def sys_status_bits(self) -> StatusBits:
        """As ``GCS::update_sensor_status_flags`` (libraries/GCS_MAVLink/GCS.cpp): GEOFENCE
        healthy whenever the fence has not failed (no fence here: not present, never
        breached; MAVProxy says "fence breach" when the bit is missing), PREARM_CHECK present,
        enabled when ARMING_CHECK is not 0 and healthy when armed or the checks pass."""
        prearm = mav.MAV_SYS_STATUS_PREARM_CHECK
        passing = self.vehicle.armed or self.prearm_refusal() is None
        return StatusBits(
            present=prearm,
            enabled=prearm if self.prearm_checks_enabled() else 0,
            healthy=mav.MAV_SYS_STATUS_GEOFENCE | (prearm if passing else 0),
        )

    def _set_arming_check(self, value: float) -> str | None:
        self.arming_check = int(value)
        return None

    def parameters(self) -> list[Param]:
        fs = self.failsafe
        return [
            Param(
                "ARMING_CHECK",
                lambda: float(self.arming_check),
                self._set_arming_check,
                0,
                2**20 - 1,
                integer=True,
            ),
            self.settings_param("GUID_TIMEOUT", fs, "guid_timeout_s", 0.1, 5.0),
            self.settings_param("DISARM_DELAY", fs, "disarm_preflight_s", 0, 127, integer=True),
            *self.limit_params(
                {
                    "WPNAV_SPEED": ("max_vxy_m_s", 100.0),
                    "WPNAV_SPEED_UP": ("max_vz_up_m_s", 100.0),
                    "WPNAV_SPEED_DN": ("max_vz_down_m_s", 100.0),
                    "PILOT_SPEED_UP": ("takeoff_speed_m_s", 100.0),
                    "LAND_SPEED": ("land_speed_m_s", 100.0),
                }
            ),
        ]
