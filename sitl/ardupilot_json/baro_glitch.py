"""The altimeter fault in the firmware's barometer, the second fault target.

ArduPilot's JSON interface has no barometer field: the SITL barometer reads the altitude of
the JSON position plus ``SIM_BARO_GLITCH`` [m] (and drift/noise; ``AP_Baro_SITL.cpp``). So the
fault goes in as that parameter, set with PARAM_SET over a second MAVLink link to the firmware
(SERIAL1, ``tcp:127.0.0.1:5762`` in SITL) whenever the true delta moved by more than
:data:`RESOLUTION_M`, at most every :data:`MIN_PERIOD_S` of simulation time. Unlike the
rangefinder target it is not in lock-step: the parameter lands a few milliseconds of wall time
after the physics drew the delta. Set SIM_BARO_COUNT = 1 so the glitched barometer is the one
the EKF uses.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mav

from sitl.mavlink.endpoint import Endpoint
from sitl.mavlink.transports import Transport, open_transport

DEFAULT_BARO_URL = "tcpout://127.0.0.1:5762"
PARAM_ID = b"SIM_BARO_GLITCH"
RESOLUTION_M = 0.002
MIN_PERIOD_S = 0.02
SIMULATOR_SYSID = 250
SIMULATOR_COMPID = mav.MAV_COMP_ID_USER1


class BaroGlitch:
    """Keeps SIM_BARO_GLITCH equal to the altimeter fault delta."""

    def __init__(
        self,
        url: str = DEFAULT_BARO_URL,
        target_system: int = 1,
        transport: Transport | None = None,
    ) -> None:
        self.endpoint = Endpoint(
            [transport if transport is not None else open_transport(url)],
            SIMULATOR_SYSID,
            SIMULATOR_COMPID,
            {},
        )
        self.target_system = target_system
        self.sent = 0
        self._value_m: float | None = None
        self._next_s = 0.0

    def update(self, now_s: float, delta_m: float) -> None:
        """Send the delta [m] when it changed enough and the last send is old enough."""
        self.endpoint.receive(64)  # PARAM_VALUE echoes and heartbeats: read and drop
        if now_s < self._next_s:
            return
        if self._value_m is not None and abs(delta_m - self._value_m) < RESOLUTION_M:
            return
        msg = mav.MAVLink_param_set_message(
            self.target_system, 1, PARAM_ID, float(delta_m), mav.MAV_PARAM_TYPE_REAL32
        )
        self.endpoint.broadcast(msg)
        self.endpoint.flush()
        self._value_m, self._next_s = delta_m, now_s + MIN_PERIOD_S
        self.sent += 1

    def close(self) -> None:
        self.endpoint.close()
