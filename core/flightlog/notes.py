"""Names of the ground station's recorded-only .tlog notes (``gcs.record.tlog_notes`` writes
them, :mod:`core.flightlog.importers` reads them back into flight-log columns)."""

from __future__ import annotations

from collections.abc import Mapping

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
