"""The binary servo packet ArduPilot SITL sends to a JSON physics backend (UDP 9002).

Layout (little endian, ``libraries/SITL/SIM_JSON.h`` servo_packet_16 / servo_packet_32)::

    uint16 magic        18458 (16 channels) or 29569 (32 channels)
    uint16 frame_rate   the firmware's physics rate [Hz] (SIM_RATE_HZ)
    uint32 frame_count  increments once per physics reply the firmware accepted
    uint16 pwm[16|32]   servo outputs [us]
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

MAGIC_16 = 18458
MAGIC_32 = 29569
_HEADER = struct.Struct("<HHI")
_CHANNELS = {MAGIC_16: 16, MAGIC_32: 32}
PACKET_BYTES = {magic: _HEADER.size + 2 * n for magic, n in _CHANNELS.items()}


class ServoPacketError(ValueError):
    """A datagram that is not a servo packet (wrong size or magic, zero frame rate)."""


@dataclass(frozen=True, slots=True)
class ServoPacket:
    """One servo packet: frame rate [Hz], frame counter and PWM per channel [us]."""

    frame_rate_hz: int
    frame_count: int
    pwm_us: tuple[int, ...]


def parse_servo_packet(data: bytes) -> ServoPacket:
    """Decode one datagram; :class:`ServoPacketError` says why it is not a servo packet."""
    if len(data) < _HEADER.size:
        raise ServoPacketError(f"{len(data)}-byte datagram is shorter than the servo header")
    magic, rate, count = _HEADER.unpack_from(data)
    n = _CHANNELS.get(magic)
    if n is None:
        raise ServoPacketError(f"bad magic {magic} (want {MAGIC_16} or {MAGIC_32})")
    if len(data) != PACKET_BYTES[magic]:
        raise ServoPacketError(
            f"{len(data)}-byte packet for magic {magic} (want {PACKET_BYTES[magic]})"
        )
    if rate == 0:
        raise ServoPacketError("frame_rate 0")
    return ServoPacket(rate, count, struct.unpack_from(f"<{n}H", data, _HEADER.size))


def encode_servo_packet(
    frame_rate_hz: int, frame_count: int, pwm_us: tuple[int, ...] | list[int]
) -> bytes:
    """The packet the firmware would send (16 or 32 channels); for stand-ins and tests."""
    magic = {16: MAGIC_16, 32: MAGIC_32}.get(len(pwm_us))
    if magic is None:
        raise ValueError(f"a servo packet has 16 or 32 channels, got {len(pwm_us)}")
    return _HEADER.pack(magic, frame_rate_hz, frame_count & 0xFFFFFFFF) + struct.pack(
        f"<{len(pwm_us)}H", *pwm_us
    )
