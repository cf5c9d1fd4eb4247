"""The telemetry budget of a link: what the requested streams and the setpoints need [bytes/s],
from the MAVLink 2 frame sizes (header 10 + payload + checksum 2, + 13 when signed; the full
payload with extensions, an upper bound: MAVLink 2 trims trailing zeros), against what a
serial line carries (8N1: 10 bits on the wire per byte, each way)."""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.link.pymavlink.setup import message_id

MAVLINK2_OVERHEAD_BYTES = 12
SIGNATURE_BYTES = 13
UART_BITS_PER_BYTE = 10  # start + 8 data + stop
IMAGE_STREAM_BYTES_PER_S = 169_000
"""The MAVLink image stream of the built-in SITL's 320 x 240 camera at 15 frames/s: 632
ENCAPSULATED_DATA/s of 267 bytes (measured, issue 25; JPEG quality 70 of the textured floor)."""
WARN_FRACTION = 0.7  # of a direction's capacity: fits, but with little margin
UPLINK_RATES_HZ = {"HEARTBEAT": 1.0, "TIMESYNC": 1.0}


def frame_bytes(name: str, signed: bool = False) -> int:
    """Wire size [bytes] of one MAVLink 2 frame of message ``name`` at its full payload."""
    payload = mavlink.mavlink_map[message_id(name)].unpacker.size
    return payload + MAVLINK2_OVERHEAD_BYTES + (SIGNATURE_BYTES if signed else 0)


def stream_bytes_per_s(rates_hz: dict[str, float], signed: bool = False) -> float:
    """Bytes per second of the messages at their rates [Hz]."""
    return sum(rate * frame_bytes(name, signed) for name, rate in rates_hz.items())


def serial_bytes_per_s(baud: int) -> float:
    """What a UART at ``baud`` carries each way [bytes/s]."""
    return baud / UART_BITS_PER_BYTE


@dataclass(frozen=True, slots=True)
class LinkBudget:
    """Down- and uplink needs [bytes/s] against the line's capacity [bytes/s, each way]."""

    baud: int
    capacity: float
    down: float
    up: float

    @property
    def fits(self) -> bool:
        return max(self.down, self.up) <= self.capacity

    @property
    def tight(self) -> bool:
        return max(self.down, self.up) > WARN_FRACTION * self.capacity

    def text(self) -> str:
        verdict = "does not fit" if not self.fits else "tight" if self.tight else "fits"
        return (
            f"link budget at {self.baud} baud ({self.capacity / 1e3:.1f} kB/s each way): "
            f"telemetry down {self.down / 1e3:.2f} kB/s ({self.down / self.capacity:.0%}), "
            f"setpoints up {self.up / 1e3:.2f} kB/s ({self.up / self.capacity:.0%}): {verdict}; "
            f"the MAVLink image stream (~{IMAGE_STREAM_BYTES_PER_S / 1e3:.0f} kB/s) "
            + (
                "would fit"
                if IMAGE_STREAM_BYTES_PER_S + self.down <= self.capacity
                else "does not fit: the camera must come another way (--video)"
            )
        )


def serial_budget(
    baud: int, downlink_hz: dict[str, float], setpoint_rate_hz: float, signed: bool = False
) -> LinkBudget:
    """The budget of a serial line at ``baud``: the vehicle's requested streams (plus its
    HEARTBEAT) down, the setpoint stream, HEARTBEAT and TIMESYNC up."""
    down = stream_bytes_per_s({"HEARTBEAT": 1.0, **downlink_hz}, signed)
    up_rates = {"SET_POSITION_TARGET_LOCAL_NED": setpoint_rate_hz, **UPLINK_RATES_HZ}
    up = stream_bytes_per_s(up_rates, signed)
    return LinkBudget(baud, serial_bytes_per_s(baud), down, up)
