"""What every autopilot personality shares: arming rules, the setpoint-stream monitor,
auto-disarm, landed state. A personality (``px4``, ``ardupilot``) adds its mode encoding,
its offboard/guided rules, its failsafes and its named parameters.

All times are simulation seconds.
"""

from __future__ import annotations

import logging
import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

from pymavlink.dialects.v20 import common as mav

from sitl.mavlink.flight import Behaviour, Event, FlightDirector, Limits, VelocityTarget
from sitl.mavlink.params import Encoding, Param

log = logging.getLogger("sitl")

Notify = Callable[[int, str], None]
"""Publish an event: (MAV_SEVERITY, text) -> STATUSTEXT on every link and the log."""


@dataclass(frozen=True, slots=True)
class Outcome:
    """Result of a command: a MAV_RESULT and, when refused, the reason (sent as STATUSTEXT)."""

    result: int
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.result == mav.MAV_RESULT_ACCEPTED


ACCEPTED = Outcome(mav.MAV_RESULT_ACCEPTED)


@dataclass(frozen=True, slots=True)
class StatusBits:
    """MAV_SYS_STATUS bits a personality adds to SYS_STATUS beyond the simulated sensors."""

    present: int = 0
    enabled: int = 0
    healthy: int = 0


def denied(reason: str) -> Outcome:
    return Outcome(mav.MAV_RESULT_DENIED, reason)


def failed(reason: str) -> Outcome:
    return Outcome(mav.MAV_RESULT_FAILED, reason)


class SetpointStream:
    """The newest velocity setpoint and its age: PX4 takes OFFBOARD while the newest setpoint
    is younger than COM_OF_LOSS_T (recency only, see ``px4.py``); ArduPilot's GUIDED timeout
    counts from it too."""

    def __init__(self) -> None:
        self.latest: VelocityTarget | None = None

    def record(self, target: VelocityTarget) -> None:
        self.latest = target

    def age_s(self, now_s: float) -> float:
        """Time since the last setpoint (inf if none yet)."""
        return math.inf if self.latest is None else now_s - self.latest.t_s


CAPABILITIES = (
    mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
)
"""AUTOPILOT_VERSION.capabilities every personality has (plus its parameter encoding's flag)."""
PARAM_ENCODING_CAPABILITY: dict[Encoding, int] = {
    "bytewise": mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE,
    "c_cast": mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST,
}


class Personality(ABC):
    """An autopilot's observable behaviour on MAVLink, over a :class:`FlightDirector`."""

    name: ClassVar[str]
    autopilot_type: ClassVar[int]
    param_encoding: ClassVar[Encoding]
    unpublished: ClassVar[frozenset[str]] = frozenset()
    """Streamable messages this autopilot does not have (never sent, refused when asked)."""
    unknown_interval: ClassVar[Outcome] = Outcome(mav.MAV_RESULT_UNSUPPORTED)
    """The answer to SET_MESSAGE_INTERVAL / REQUEST_MESSAGE for a message it cannot send."""
    data_stream_groups: ClassVar[dict[int, tuple[str, ...]]] = {}
    """REQUEST_DATA_STREAM group -> messages (ArduPilot only; PX4 ignores the message)."""
    takes_setup_signing: ClassVar[bool] = False
    """Whether SETUP_SIGNING sets the vehicle's key (``sitl.mavlink.router``)."""

    def __init__(self, settings: Any, vehicle: Any, notify: Notify) -> None:
        self.settings = settings
        self.failsafe = settings.autopilot.failsafe
        self.limits = Limits.from_settings(settings)
        self.director = FlightDirector(vehicle, self.limits)
        self.notify = notify
        self.setpoints = SetpointStream()
        self._armed_at_s = 0.0
        self._airborne = False
        self._landed_since_s: float | None = None

    @property
    def capabilities(self) -> int:
        """AUTOPILOT_VERSION.capabilities (MAV_PROTOCOL_CAPABILITY bits)."""
        return CAPABILITIES | PARAM_ENCODING_CAPABILITY[self.param_encoding]

    @property
    def vehicle(self) -> Any:
        return self.director.vehicle

    def replace_vehicle(self, vehicle: Any) -> None:
        """Swap in a rebuilt vehicle (only while disarmed: a new GE or fault model)."""
        self.director.vehicle = vehicle
        self.director.idle()

    # -- what the personality defines -----------------------------------------------------------

    @property
    @abstractmethod
    def mode_name(self) -> str: ...

    @abstractmethod
    def heartbeat_modes(self) -> tuple[int, int]:
        """(base_mode, custom_mode) of HEARTBEAT."""

    @abstractmethod
    def request_mode(
        self, now_s: float, base_mode: int, custom_mode: int, sub_mode: int
    ) -> Outcome:
        """DO_SET_MODE / SET_MODE."""

    def split_custom_mode(self, custom_mode: int) -> tuple[int, int]:
        """SET_MODE's custom_mode word as DO_SET_MODE's (param2, param3)."""
        return custom_mode, 0

    @abstractmethod
    def takeoff(self, now_s: float, altitude_param: float) -> Outcome:
        """MAV_CMD_NAV_TAKEOFF with its param7 as sent."""

    @abstractmethod
    def land(self, now_s: float) -> Outcome:
        """MAV_CMD_NAV_LAND."""

    @abstractmethod
    def on_setpoint(self, target: VelocityTarget) -> Outcome:
        """A velocity setpoint addressed to us; ``ok`` if it was used."""

    @abstractmethod
    def arming_refusal(self) -> str | None:
        """Why the current mode does not allow arming, or None."""

    @abstractmethod
    def parameters(self) -> list[Param]:
        """The personality's named parameters (firmware names)."""

    @abstractmethod
    def sys_status_bits(self) -> StatusBits:
        """What this autopilot reports in SYS_STATUS besides the sensors (fence, pre-arm)."""

    def prearm_checks_enabled(self) -> bool:
        """False when the pre-arm checks are switched off (ArduPilot's ARMING_CHECK 0)."""
        return True

    def prearm_refusal(self) -> str | None:
        """Why arming would be refused now (an unhealthy sensor, the mode), or None."""
        unhealthy = self.settings.autopilot.unhealthy_sensors
        if unhealthy and self.prearm_checks_enabled():
            return f"PreArm: {', '.join(unhealthy)} unhealthy"
        return self.arming_refusal()

    @abstractmethod
    def _on_event(self, now_s: float, event: Event) -> None:
        """React to a finished take-off or a touchdown."""

    @abstractmethod
    def _on_disarmed(self) -> None:
        """Adjust the mode after a disarm."""

    @abstractmethod
    def _update_mode(self, now_s: float) -> None:
        """Timeouts and failsafes."""

    # -- shared rules ----------------------------------------------------------------------------

    def arm(self, now_s: float, force: bool = False) -> Outcome:
        v = self.vehicle
        if v.armed:
            return ACCEPTED
        if not v.on_ground and not force:
            return denied("Arming denied: vehicle is in the air")
        refusal = self.prearm_refusal()
        if refusal is not None and not force:
            return denied(refusal)
        v.arm()
        self._armed_at_s, self._airborne, self._landed_since_s = now_s, False, None
        self.notify(mav.MAV_SEVERITY_INFO, "Armed" + (" (forced)" if force else ""))
        return ACCEPTED

    def disarm(self, now_s: float, force: bool = False, why: str = "") -> Outcome:
        v = self.vehicle
        if not v.armed:
            return ACCEPTED
        if not v.on_ground and not force:
            return denied("Disarming denied: not landed")
        v.disarm(forced=force)
        self.director.idle()
        self._on_disarmed()
        self.notify(mav.MAV_SEVERITY_INFO, f"Disarmed{': ' + why if why else ''}")
        return ACCEPTED

    def update(self, now_s: float) -> None:
        """Once per control period, before the physics steps."""
        event = self.director.update()
        if event is not None:
            self._on_event(now_s, event)
        self._auto_disarm(now_s)
        self._update_mode(now_s)

    def _auto_disarm(self, now_s: float) -> None:
        v, fs = self.vehicle, self.failsafe
        if not v.armed:
            return
        if not v.on_ground:
            self._airborne, self._landed_since_s = True, None
            return
        if self._landed_since_s is None:
            self._landed_since_s = now_s
        if self.director.behaviour is Behaviour.TAKEOFF:
            return
        if self._airborne and now_s - self._landed_since_s >= fs.disarm_after_land_s:
            self.disarm(now_s, why="landed")
        elif (
            not self._airborne
            and fs.disarm_preflight_s > 0.0
            and now_s - self._armed_at_s >= fs.disarm_preflight_s
        ):
            self.disarm(now_s, why=f"no takeoff within {fs.disarm_preflight_s:g} s")

    @property
    def system_status(self) -> int:
        return mav.MAV_STATE_ACTIVE if self.vehicle.armed else mav.MAV_STATE_STANDBY

    @property
    def landed_state(self) -> int:
        v, b = self.vehicle, self.director.behaviour
        if v.on_ground:
            return mav.MAV_LANDED_STATE_ON_GROUND
        if b is Behaviour.TAKEOFF:
            return mav.MAV_LANDED_STATE_TAKEOFF
        if b is Behaviour.LAND:
            return mav.MAV_LANDED_STATE_LANDING
        return mav.MAV_LANDED_STATE_IN_AIR

    def limit_params(self, prefix_names: dict[str, tuple[str, float]]) -> list[Param]:
        """Parameters over the director's :class:`Limits` fields: name -> (field, unit scale)."""
        out = []
        for name, (field, scale) in prefix_names.items():
            out.append(
                Param(
                    name,
                    get=lambda f=field, k=scale: getattr(self.limits, f) * k,  # type: ignore[misc]
                    set=lambda x, f=field, k=scale: setattr(self.limits, f, x / k),  # type: ignore[misc]
                    lower=0.01 * scale,
                    upper=10.0 * scale,
                )
            )
        return out

    def settings_param(
        self, name: str, obj: Any, field: str, lower: float, upper: float, integer: bool = False
    ) -> Param:
        """A parameter over a pydantic settings field (validated again on assignment)."""

        def write(x: float) -> str | None:
            try:
                setattr(obj, field, int(x) if integer else x)
            except ValueError as err:
                return f"{name}: {err}"
            return None

        return Param(name, lambda: float(getattr(obj, field)), write, lower, upper, integer)
