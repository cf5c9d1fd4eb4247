"""The ground station's own signals written into the flight's .tlog as NAMED_VALUE_FLOAT.

They are recorded, not sent: the vehicle never sees them. With them a .tlog holds the whole
flight-log contract (``gcs convert``), not only what the vehicle said.
"""

from __future__ import annotations

from collections.abc import Mapping

from pymavlink.dialects.v20 import common as mavlink2

from gcs.link.tlog import TlogWriter

#: flight-log column -> NAMED_VALUE_FLOAT name (at most 10 characters). vz_cmd is not among
#: them: the SET_POSITION_TARGET_LOCAL_NED actually sent is in the .tlog already.
NOTE_NAMES: Mapping[str, str] = {
    "z_ref": "Z_REF",
    "z_vision": "Z_VISION",
    "fault_flag": "FAULT",
    "j": "J_EVAL",
}


#: NAMED_VALUE_FLOAT name -> flight-log column, for readers (with the SITL's fault truth)
NOTE_COLUMNS: Mapping[str, str] = {
    **{name: column for column, name in NOTE_NAMES.items()},
    "ALT_DELTA": "delta_true",
}


class TlogNotes:
    """Packs GCS signals as NAMED_VALUE_FLOAT from ``system``/``component`` into ``tlog``."""

    def __init__(self, tlog: TlogWriter, system: int, component: int) -> None:
        self._tlog = tlog
        self._mav = mavlink2.MAVLink(None, srcSystem=system, srcComponent=component)

    def write(self, t_s: float, values: Mapping[str, float | None]) -> None:
        """Record ``values`` (flight-log column names) at vehicle time ``t_s`` [s]."""
        boot_ms = max(0, round(t_s * 1e3)) & 0xFFFFFFFF
        for column, value in values.items():
            if value is None or column not in NOTE_NAMES:
                continue
            msg = self._mav.named_value_float_encode(boot_ms, NOTE_NAMES[column].encode(), value)
            self._tlog.write(bytes(msg.pack(self._mav)))
