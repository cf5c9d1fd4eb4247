"""PX4 personality, modelled on PX4's own behaviour and parameters.

- HEARTBEAT: autopilot MAV_AUTOPILOT_PX4, base_mode with MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
  custom_mode = ``main << 16 | sub << 24`` as in PX4's ``px4_custom_mode.h``.
- OFFBOARD is accepted as soon as one setpoint arrived within COM_OF_LOSS_T: PX4 checks
  recency only (``src/modules/commander/HealthAndArmingChecks/checks/offboardCheck.cpp``:
  ``offboard_control_signal_lost`` unless the last offboard_control_mode is younger than
  COM_OF_LOSS_T; the ">1 s at 2 Hz" of PX4's docs is not in the code), so MAVSDK's offboard
  example (one set_velocity_ned, then start) works. Losing setpoints for COM_OF_LOSS_T
  seconds triggers the failsafe: Hold for COM_FAIL_ACT_T seconds, then the COM_OBL_RC_ACT
  action (Land, or keep Hold).
- Take-off (AUTO_TAKEOFF) climbs MIS_TAKEOFF_ALT (or to NAV_TAKEOFF's param7, AMSL, never below the
  current altitude: a lower one is raised to it with a warning, as Navigator does) and then
  switches to Hold (AUTO_LOITER), as PX4 does. Auto-disarm after landing (COM_DISARM_LAND) and
  when no take-off follows arming (COM_DISARM_PRFLT).
- Without a manual control link the manual modes (MANUAL, STABILIZED, ACRO) are refused;
  POSCTL and ALTCTL hold position, as with centred sticks.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

from pymavlink.dialects.v20 import common as mav

from core.mavlink.encodings import (
    Px4AutoSub,
    Px4Main,
    number_name,
    px4_custom_mode,
    px4_main_sub,
)
from sitl.mavlink.flight import Event, VelocityTarget
from sitl.mavlink.params import Encoding, Param
from sitl.mavlink.personality import (
    ACCEPTED,
    Notify,
    Outcome,
    Personality,
    StatusBits,
    denied,
)

Mode = tuple[int, int]
"""(main, sub) as in :mod:`core.mavlink.encodings`; sub is 0 outside AUTO."""
POSCTL: Mode = (Px4Main.POSCTL, 0)
ALTCTL: Mode = (Px4Main.ALTCTL, 0)
HOLD: Mode = (Px4Main.AUTO, Px4AutoSub.LOITER)
TAKEOFF: Mode = (Px4Main.AUTO, Px4AutoSub.TAKEOFF)
LAND: Mode = (Px4Main.AUTO, Px4AutoSub.LAND)
OFFBOARD: Mode = (Px4Main.OFFBOARD, 0)
SUPPORTED: frozenset[Mode] = frozenset({POSCTL, ALTCTL, HOLD, TAKEOFF, LAND, OFFBOARD})
OBL_ACT_LAND, OBL_ACT_HOLD = 4, 5
"""COM_OBL_RC_ACT values this simulator implements (PX4: 4 = Land, 5 = Hold)."""
AUTO_SHOWN_AS: dict[int, str] = {Px4AutoSub.READY: "AUTO_READY", Px4AutoSub.LOITER: "HOLD"}
"""AUTO sub modes whose shown name is not their px4_custom_mode.h name."""


def custom_mode(mode: Mode) -> int:
    """PX4's custom_mode word of a (main, sub) mode."""
    return px4_custom_mode(*mode)


def decode_custom_mode(value: int) -> Mode:
    """Inverse of :func:`custom_mode`."""
    return px4_main_sub(value)


def mode_name(mode: Mode) -> str:
    main, sub = mode
    if main == Px4Main.AUTO:
        return AUTO_SHOWN_AS.get(sub) or number_name(Px4AutoSub, sub) or f"AUTO_{sub}"
    return number_name(Px4Main, main) or f"MODE_{main}"


class Px4(Personality):
    """PX4 multicopter on MAVLink."""

    name: ClassVar[str] = "px4"
    autopilot_type: ClassVar[int] = mav.MAV_AUTOPILOT_PX4
    param_encoding: ClassVar[Encoding] = "bytewise"

    def __init__(self, settings: Any, vehicle: Any, notify: Notify) -> None:
        super().__init__(settings, vehicle, notify)
        self.mode: Mode = HOLD
        self.takeoff_alt_m = float(self.settings.autopilot.takeoff_altitude_m)
        self.loss_action = (
            OBL_ACT_LAND if self.failsafe.offboard_loss_action == "land" else OBL_ACT_HOLD
        )
        self._failsafe_since_s: float | None = None

    @property
    def mode_name(self) -> str:
        return mode_name(self.mode)

    def heartbeat_modes(self) -> tuple[int, int]:
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
        if self.mode[0] in (Px4Main.AUTO, Px4Main.OFFBOARD, Px4Main.POSCTL):
            base |= mav.MAV_MODE_FLAG_GUIDED_ENABLED
        if self.mode[0] == Px4Main.AUTO:
            base |= mav.MAV_MODE_FLAG_AUTO_ENABLED
        if self.vehicle.armed:
            base |= mav.MAV_MODE_FLAG_SAFETY_ARMED
        return base, custom_mode(self.mode)

    def _enter(self, mode: Mode, takeoff_target_m: float | None = None) -> None:
        """Switch mode and start its behaviour (take-off: to ``takeoff_target_m`` above home,
        or MIS_TAKEOFF_ALT above the current altitude)."""
        self.mode = mode
        d = self.director
        if mode == LAND:
            d.land()
        elif mode == OFFBOARD:
            d.follow(self.setpoints.latest)
        elif mode == TAKEOFF:
            if takeoff_target_m is None:
                takeoff_target_m = float(self.vehicle.estimate.pos_m[2]) + self.takeoff_alt_m
                self.notify(
                    mav.MAV_SEVERITY_INFO,
                    f"Using default takeoff altitude: {self.takeoff_alt_m:.1f} m",
                )
            d.takeoff(takeoff_target_m)
        else:
            d.hold()

    def request_mode(
        self, now_s: float, base_mode: int, custom_mode: int, sub_mode: int
    ) -> Outcome:
        if not int(base_mode) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return denied("Mode change needs MAV_MODE_FLAG_CUSTOM_MODE_ENABLED")
        main = int(custom_mode)
        mode: Mode = (main, int(sub_mode) if main == Px4Main.AUTO else 0)
        if mode not in SUPPORTED:
            return denied(f"Mode {mode_name(mode)} not available in this simulator")
        if mode == OFFBOARD and self.setpoints.age_s(now_s) > self.failsafe.com_of_loss_t_s:
            return denied(
                f"Offboard denied: no setpoint within COM_OF_LOSS_T "
                f"({self.failsafe.com_of_loss_t_s:g} s)"
            )
        if mode == TAKEOFF and not self.vehicle.armed:
            return denied("Takeoff denied: disarmed")
        self._failsafe_since_s = None
        if mode == self.mode:
            return ACCEPTED
        self._enter(mode)
        return ACCEPTED

    def split_custom_mode(self, custom_mode: int) -> tuple[int, int]:
        return decode_custom_mode(custom_mode)

    def takeoff(self, now_s: float, altitude_param: float) -> Outcome:
        """As PX4's Navigator (``src/modules/navigator/takeoff.cpp``,
        ``Takeoff::set_takeoff_position``): param7 is the target AMSL; a target below the
        current altitude is raised to it ("Already higher than takeoff altitude", critical:
        the vehicle stays where it is), none (NaN) means MIS_TAKEOFF_ALT above it ("Using
        default takeoff altitude"). Commander accepts the command once armed."""
        v = self.vehicle
        if not v.armed:
            return denied("Takeoff denied: disarmed")
        if not v.on_ground:
            return denied("Takeoff denied: already flying")
        self._failsafe_since_s = None
        target = None
        if math.isfinite(altitude_param):
            target = altitude_param - self.settings.autopilot.home_alt_amsl_m
            here = float(v.estimate.pos_m[2])
            if target < here:  # "let's not go down"
                target = here
                self.notify(mav.MAV_SEVERITY_CRITICAL, "Already higher than takeoff altitude")
        self._enter(TAKEOFF, target)
        return ACCEPTED

    def land(self, now_s: float) -> Outcome:
        if not self.vehicle.armed:
            return denied("Land denied: disarmed")
        self._failsafe_since_s = None
        self._enter(LAND)
        return ACCEPTED

    def on_setpoint(self, target: VelocityTarget) -> Outcome:
        self.setpoints.record(target)
        if self.mode == OFFBOARD and self._failsafe_since_s is None:
            self.director.follow(target)
        return ACCEPTED

    def sys_status_bits(self) -> StatusBits:
        """As PX4's SYS_STATUS stream (``src/modules/mavlink/streams/SYS_STATUS.hpp``):
        PREARM_CHECK in the health word only, set when the current mode can be armed; no
        GEOFENCE bits (PX4 reports its geofence elsewhere)."""
        can_arm = self.prearm_refusal() is None
        return StatusBits(healthy=mav.MAV_SYS_STATUS_PREARM_CHECK if can_arm else 0)

    def arming_refusal(self) -> str | None:
        if self.mode == OFFBOARD and not self.setpoints.latest:
            return "Arming denied: no offboard setpoints"
        if self.mode == LAND:
            return "Arming denied: not in a mode that allows arming (LAND)"
        return None

    def _on_event(self, now_s: float, event: Event) -> None:
        if event is Event.TAKEOFF_COMPLETE and self.mode == TAKEOFF:
            self.mode = HOLD  # the director already holds at the take-off altitude
            self.notify(mav.MAV_SEVERITY_INFO, "Takeoff complete, holding")
        elif event is Event.TOUCHDOWN:
            self.notify(mav.MAV_SEVERITY_INFO, "Landing detected")

    def _on_disarmed(self) -> None:
        self._failsafe_since_s = None
        if self.mode in (LAND, TAKEOFF):
            self.mode = HOLD

    def _update_mode(self, now_s: float) -> None:
        fs = self.failsafe
        if not self.vehicle.armed:
            return
        if (
            self.mode == OFFBOARD
            and self._failsafe_since_s is None
            and self.setpoints.age_s(now_s) > fs.com_of_loss_t_s
        ):
            self._failsafe_since_s = now_s
            self._enter(HOLD)
            self.notify(mav.MAV_SEVERITY_WARNING, "Failsafe: offboard signal lost, holding")
        if (
            self._failsafe_since_s is not None
            and self.mode == HOLD
            and self.loss_action == OBL_ACT_LAND
            and now_s - self._failsafe_since_s >= fs.hold_before_land_s
        ):
            self._failsafe_since_s = None
            self._enter(LAND)
            self.notify(mav.MAV_SEVERITY_CRITICAL, "Failsafe: offboard lost, landing")

    def parameters(self) -> list[Param]:
        fs = self.failsafe

        def set_loss_action(x: float) -> str | None:
            if int(x) not in (OBL_ACT_LAND, OBL_ACT_HOLD):
                return "COM_OBL_RC_ACT: this simulator implements 4 (Land) and 5 (Hold)"
            self.loss_action = int(x)
            return None

        def set_takeoff_alt(x: float) -> str | None:
            self.takeoff_alt_m = x
            return None

        return [
            self.settings_param("COM_OF_LOSS_T", fs, "com_of_loss_t_s", 0.01, 60.0),
            self.settings_param("COM_FAIL_ACT_T", fs, "hold_before_land_s", 0.0, 60.0),
            Param("COM_OBL_RC_ACT", lambda: float(self.loss_action), set_loss_action, 0, 7, True),
            self.settings_param("COM_DISARM_LAND", fs, "disarm_after_land_s", 0.0, 60.0),
            self.settings_param("COM_DISARM_PRFLT", fs, "disarm_preflight_s", 0.0, 600.0),
            Param("MIS_TAKEOFF_ALT", lambda: self.takeoff_alt_m, set_takeoff_alt, 0.2, 100.0),
            *self.limit_params(
                {
                    "MPC_XY_VEL_MAX": ("max_vxy_m_s", 1.0),
                    "MPC_Z_VEL_MAX_UP": ("max_vz_up_m_s", 1.0),
                    "MPC_Z_VEL_MAX_DN": ("max_vz_down_m_s", 1.0),
                    "MPC_TKO_SPEED": ("takeoff_speed_m_s", 1.0),
                    "MPC_LAND_SPEED": ("land_speed_m_s", 1.0),
                    "MPC_YAWRAUTO_MAX": ("max_yaw_rate_rad_s", math.degrees(1.0)),
                }
            ),
        ]
