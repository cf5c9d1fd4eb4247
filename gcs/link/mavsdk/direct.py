"""MavlinkDirect's JSON messages: their fields, and a JSON value as pymavlink takes it."""

from __future__ import annotations

import json
from typing import Any

from mavsdk.plugins.mavlink_direct import MavlinkMessage


def json_fields(msg: MavlinkMessage) -> dict[str, Any]:
    return json.loads(msg.fields_json) if msg.fields_json else {}


def wire_value(value: Any) -> Any:
    """JSON field -> what the pymavlink constructor takes (text stays str, packed as bytes)."""
    return value.encode("latin-1") if isinstance(value, str) else value
