"""A minimal PX4 ULog written by hand, for the .ulg readers."""

from __future__ import annotations

import struct


def ulog_bytes() -> bytes:
    """A minimal PX4 ULog (format definitions, subscriptions and data) per the ULog spec."""

    def msg(kind: str, payload: bytes) -> bytes:
        return struct.pack("<HB", len(payload), ord(kind)) + payload

    out = b"ULog\x01\x12\x35" + b"\x01" + struct.pack("<Q", 0)
    out += msg("B", bytes(16) + struct.pack("<QQQ", 0, 0, 0))
    out += msg("F", b"vehicle_local_position:uint64_t timestamp;float z;float vz;float x;float y;")
    out += msg("F", b"vehicle_local_position_groundtruth:uint64_t timestamp;float z;float vz;")
    out += msg("A", struct.pack("<BH", 0, 1) + b"vehicle_local_position")
    out += msg("A", struct.pack("<BH", 0, 2) + b"vehicle_local_position_groundtruth")
    for k in range(40):
        t_us = 1_000_000 + k * 10_000
        z_up = 0.8 + 0.01 * k
        out += msg("D", struct.pack("<HQffff", 1, t_us, -z_up, -1.0, 0.0, 0.0))
        out += msg("D", struct.pack("<HQff", 2, t_us, -(z_up - 0.02), -1.0))
    return out
