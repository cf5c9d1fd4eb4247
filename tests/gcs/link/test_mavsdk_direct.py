"""MavlinkDirect's JSON fields -> pymavlink messages (gcs.link.mavsdk.direct)."""

from __future__ import annotations

import json
import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.link.mavsdk.direct import wire_value


def rebuild(cls: type, fields_json: str) -> object:
    fields = json.loads(fields_json)
    return cls(
        **{n: wire_value(fields[n], t) for n, t in zip(cls.fieldnames, cls.fieldtypes, strict=True)}
    )


def test_null_float_fields_come_back_as_nan_and_the_message_packs() -> None:
    # PX4 answers a velocity-only setpoint with NaN position/acceleration/yaw fields; MavlinkDirect
    # writes them as null (real PX4 2026-12-25: "required argument is not a float" on repack).
    cls = mavlink.MAVLink_position_target_local_ned_message
    text = json.dumps(
        {"time_boot_ms": 1234, "coordinate_frame": 1, "type_mask": 0x0DC7, "x": None, "y": None,
         "z": None, "vx": 0.0, "vy": 0.0, "vz": -0.25, "afx": None, "afy": None, "afz": None,
         "yaw": None, "yaw_rate": None}
    )  # fmt: skip
    msg = rebuild(cls, text)
    packet = msg.pack(mavlink.MAVLink(None))  # type: ignore[attr-defined]
    back = mavlink.MAVLink(None).decode(bytearray(packet))
    assert math.isnan(back.x) and math.isnan(back.yaw)
    assert back.vz == -0.25 and back.type_mask == 0x0DC7


def test_arrays_text_and_integers() -> None:
    assert wire_value([1.0, None], "float")[0] == 1.0
    assert math.isnan(wire_value([1.0, None], "float")[1])
    assert wire_value("hello", "char") == b"hello"
    assert wire_value(7, "uint8_t") == 7
    assert wire_value(None, "uint8_t") is None  # not a float field: left to fail as malformed
