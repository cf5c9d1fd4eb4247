"""MavlinkDirect's JSON messages: their fields, and a JSON value as pymavlink takes it."""

from __future__ import annotations

import json
import math
from typing import Any

from mavsdk.plugins.mavlink_direct import MavlinkMessage


def json_fields(msg: MavlinkMessage) -> dict[str, Any]:
    return json.loads(msg.fields_json) if msg.fields_json else {}


FLOAT_TYPES = frozenset({"float", "double"})


def wire_value(value: Any, field_type: str = "") -> Any:
    """JSON field -> what the pymavlink constructor takes: text as bytes, and a float field's
    ``null`` (MavlinkDirect writes NaN so; PX4 sends NaN for the unused fields of
    POSITION_TARGET_LOCAL_NED, for one) as NaN again, also inside arrays. ``field_type`` is
    the field's MAVLink type (pymavlink's ``fieldtypes``)."""
    if isinstance(value, str):
        return value.encode("latin-1")
    if isinstance(value, list):
        return [wire_value(v, field_type) for v in value]
    if value is None and field_type in FLOAT_TYPES:
        return math.nan
    return value
