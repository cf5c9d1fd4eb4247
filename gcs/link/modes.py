"""THE one place for flight-mode numbers, setpoint type masks and MAVLink frames.

Mode names used by the rest of the code are autopilot-neutral: ``offboard`` is PX4 OFFBOARD and
ArduPilot Copter GUIDED (external velocity targets); the others map as the table below says.
PX4 packs its mode into HEARTBEAT.custom_mode as ``main << 16 | sub << 24``
(px4_custom_mode.h); ArduPilot Copter's custom_mode is its mode number (ArduCopter/mode.h).
Both are set with MAV_CMD_DO_SET_MODE (param1 = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
param2 = custom main mode, param3 = PX4 sub mode).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from pymavlink.dialects.v20 import ardupilotmega as mavlink


class Autopilot(IntEnum):
    """The autopilot families the link knows (HEARTBEAT.autopilot)."""

    PX4 = mavlink.MAV_AUTOPILOT_PX4
    ARDUPILOT = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA


class Px4Main(IntEnum):
    MANUAL = 1
    ALTCTL = 2
    POSCTL = 3
    AUTO = 4
    ACRO = 5
    OFFBOARD = 6
    STABILIZED = 7
    RATTITUDE = 8


class Px4AutoSub(IntEnum):
    READY = 1
    TAKEOFF = 2
    LOITER = 3
    MISSION = 4
    RTL = 5
    LAND = 6


class CopterMode(IntEnum):
    """ArduPilot Copter custom_mode numbers."""

    STABILIZE = 0
    ACRO = 1
    ALT_HOLD = 2
    AUTO = 3
    GUIDED = 4
    LOITER = 5
    RTL = 6
    CIRCLE = 7
    LAND = 9
    POSHOLD = 16
    BRAKE = 17


@dataclass(frozen=True, slots=True)
class Px4Mode:
    main: int
    sub: int = 0

    @property
    def custom_mode(self) -> int:
        return (self.main << 16) | (self.sub << 24)


# neutral name -> PX4 (main, sub) and ArduPilot Copter mode
PX4_MODES: dict[str, Px4Mode] = {
    "manual": Px4Mode(Px4Main.MANUAL),
    "stabilized": Px4Mode(Px4Main.STABILIZED),
    "altitude": Px4Mode(Px4Main.ALTCTL),
    "position": Px4Mode(Px4Main.POSCTL),
    "offboard": Px4Mode(Px4Main.OFFBOARD),
    "takeoff": Px4Mode(Px4Main.AUTO, Px4AutoSub.TAKEOFF),
    "hold": Px4Mode(Px4Main.AUTO, Px4AutoSub.LOITER),
    "land": Px4Mode(Px4Main.AUTO, Px4AutoSub.LAND),
    "rtl": Px4Mode(Px4Main.AUTO, Px4AutoSub.RTL),
    "mission": Px4Mode(Px4Main.AUTO, Px4AutoSub.MISSION),
    "ready": Px4Mode(Px4Main.AUTO, Px4AutoSub.READY),
}
COPTER_MODES: dict[str, CopterMode] = {
    "stabilized": CopterMode.STABILIZE,
    "altitude": CopterMode.ALT_HOLD,
    "position": CopterMode.LOITER,
    "offboard": CopterMode.GUIDED,
    "hold": CopterMode.BRAKE,
    "land": CopterMode.LAND,
    "rtl": CopterMode.RTL,
    "mission": CopterMode.AUTO,
    "poshold": CopterMode.POSHOLD,
    "acro": CopterMode.ACRO,
}


class UnknownModeError(ValueError):
    """A mode name the autopilot does not have; the message lists the ones it has."""


def autopilot_of(heartbeat_autopilot: int) -> Autopilot:
    """The autopilot family of a HEARTBEAT.autopilot value; a ValueError names any other value."""
    try:
        return Autopilot(heartbeat_autopilot)
    except ValueError:
        raise ValueError(
            f"unsupported autopilot type {heartbeat_autopilot} in HEARTBEAT "
            f"(supported: PX4={Autopilot.PX4.value}, "
            f"ArduPilot={Autopilot.ARDUPILOT.value})"
        ) from None


def mode_command_params(autopilot: Autopilot, name: str) -> tuple[float, float, float]:
    """(param1, param2, param3) of MAV_CMD_DO_SET_MODE for the neutral mode ``name``."""
    flag = float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
    if autopilot is Autopilot.PX4:
        px4 = PX4_MODES.get(name)
        if px4 is None:
            raise UnknownModeError(f"PX4 has no mode {name!r}; modes: {sorted(PX4_MODES)}")
        return flag, float(px4.main), float(px4.sub)
    copter = COPTER_MODES.get(name)
    if copter is None:
        raise UnknownModeError(
            f"ArduPilot Copter has no mode {name!r}; modes: {sorted(COPTER_MODES)}"
        )
    return flag, float(copter), 0.0


def mode_name(autopilot: Autopilot, custom_mode: int) -> str:
    """Neutral name of HEARTBEAT.custom_mode, or e.g. ``px4:main=4,sub=9`` when unnamed."""
    if autopilot is Autopilot.PX4:
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        for name, m in PX4_MODES.items():
            if m.main == main and (m.main != Px4Main.AUTO or m.sub == sub):
                return name
        return f"px4:main={main},sub={sub}"
    for name, number in COPTER_MODES.items():
        if number == custom_mode:
            return name
    return f"copter:{custom_mode}"


# SET_POSITION_TARGET_*.type_mask: a set bit means "ignore this field".
_IGNORE_POSITION = (
    mavlink.POSITION_TARGET_TYPEMASK_X_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_Y_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_Z_IGNORE
)
_IGNORE_ACCEL = (
    mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
)
TYPE_MASK_VELOCITY = (
    _IGNORE_POSITION
    | _IGNORE_ACCEL
    | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
)  # 3527
TYPE_MASK_VELOCITY_YAW = TYPE_MASK_VELOCITY & ~mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE  # 2503
TYPE_MASK_VELOCITY_YAW_RATE = (
    TYPE_MASK_VELOCITY & ~mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
)  # 1479

FRAME_LOCAL_NED = mavlink.MAV_FRAME_LOCAL_NED  # 1: velocities north, east, down
FRAME_BODY_NED = mavlink.MAV_FRAME_BODY_NED  # 8: velocities forward, right, down (body yaw)
