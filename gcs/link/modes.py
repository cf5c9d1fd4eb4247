"""Autopilot-neutral flight-mode names <-> PX4 and ArduPilot Copter modes, for the GCS's link.

Mode names used by the rest of the code are autopilot-neutral: ``offboard`` is PX4 OFFBOARD and
ArduPilot Copter GUIDED (external velocity targets); the others map as the tables below say.
The numbers themselves (PX4 main/sub modes and their custom_mode packing, ArduCopter mode
numbers, SET_POSITION_TARGET type masks) are the ones the SITL uses, in
:mod:`core.mavlink.encodings`. Both autopilots are set with MAV_CMD_DO_SET_MODE
(param1 = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, param2 = custom main mode, param3 = PX4 sub mode).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from core.mavlink.encodings import CopterMode, Px4AutoSub, Px4Main, px4_main_sub


class Autopilot(IntEnum):
    """The autopilot families the link knows (HEARTBEAT.autopilot)."""

    PX4 = mavlink.MAV_AUTOPILOT_PX4
    ARDUPILOT = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA


@dataclass(frozen=True, slots=True)
class Px4Mode:
    """A PX4 mode: main mode and, for AUTO, its sub mode (0 otherwise)."""

    main: int
    sub: int = 0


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
        main, sub = px4_main_sub(custom_mode)
        for name, m in PX4_MODES.items():
            if m.main == main and (m.main != Px4Main.AUTO or m.sub == sub):
                return name
        return f"px4:main={main},sub={sub}"
    for name, number in COPTER_MODES.items():
        if number == custom_mode:
            return name
    return f"copter:{custom_mode}"


FRAME_LOCAL_NED = mavlink.MAV_FRAME_LOCAL_NED  # 1: velocities north, east, down
FRAME_BODY_NED = mavlink.MAV_FRAME_BODY_NED  # 8: velocities forward, right, down (body yaw)
