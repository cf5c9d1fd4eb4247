"""MavlinkDirect's JSON messages: their fields, a JSON value as pymavlink takes it, and a
pymavlink message as MavlinkDirect sends it."""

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


def json_value(value: Any) -> Any:
    """A pymavlink field value -> MavlinkDirect's JSON: bytes (char arrays) as text, NaN as
    ``null`` (the inverse of :func:`wire_value`)."""
    if isinstance(value, bytes):
        return value.rstrip(b"\0").decode("latin-1")
    if isinstance(value, list):
        return [json_value(v) for v in value]
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def direct_message(msg: Any, target: tuple[int, int]) -> MavlinkMessage:
    """A pymavlink message as MavlinkDirect sends it to ``target`` (system, component)."""
    fields = {name: json_value(getattr(msg, name)) for name in msg.fieldnames}
    return MavlinkMessage(msg.get_type(), 0, 0, target[0], target[1], json.dumps(fields))
