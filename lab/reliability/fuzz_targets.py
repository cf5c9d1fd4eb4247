"""Fuzz targets: every input path of the bridge as a function of raw input, with the invariant
it must keep. A target returns normally or raises its documented clear error (listed in
``CLEAR_ERRORS``); anything else (or an AssertionError) is a crash. Shared by the hypothesis
property tests (``tests/test_fuzz_*.py``) and the atheris harnesses (``fuzz/``).

- MAVLink receive path of the SITL: decode -> router -> commands/setpoints/params -> one
  control tick; the vehicle state stays finite.
- MAVLink receive path of the GCS: parse -> target filter -> bus -> telemetry conversions
  and the frame reassembler.
- The frame reassembler on its own (absurd handshakes: 65535 packets, huge or negative sizes).
- The config loader, the flight-log importers (CSV, .tlog, .ulg).
"""

from __future__ import annotations

import asyncio
import functools
import math
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mav

INT_RANGES = {
    "int8_t": (-(2**7), 2**7 - 1),
    "uint8_t": (0, 2**8 - 1),
    "int16_t": (-(2**15), 2**15 - 1),
    "uint16_t": (0, 2**16 - 1),
    "int32_t": (-(2**31), 2**31 - 1),
    "uint32_t": (0, 2**32 - 1),
    "int64_t": (-(2**63), 2**63 - 1),
    "uint64_t": (0, 2**64 - 1),
}
FLOAT_TYPES = frozenset({"float", "double"})
ABSURD_FLOATS = (math.nan, math.inf, -math.inf, 3.4e38, -3.4e38, 1e-45, 0.0, -0.0)
"""Float values a hostile sender picks first (NaN, infinities, the float32 extremes)."""

VEHICLE_INPUT = (
    mav.MAVLink_command_long_message,
    mav.MAVLink_command_int_message,
    mav.MAVLink_set_position_target_local_ned_message,
    mav.MAVLink_set_mode_message,
    mav.MAVLink_param_set_message,
    mav.MAVLink_param_request_read_message,
    mav.MAVLink_param_request_list_message,
    mav.MAVLink_timesync_message,
    mav.MAVLink_mission_request_list_message,
    mav.MAVLink_heartbeat_message,
    mav.MAVLink_set_attitude_target_message,
)
"""What a ground station sends a vehicle (the handled messages and a few others)."""
GCS_INPUT = (
    mav.MAVLink_heartbeat_message,
    mav.MAVLink_altitude_message,
    mav.MAVLink_local_position_ned_message,
    mav.MAVLink_attitude_message,
    mav.MAVLink_highres_imu_message,
    mav.MAVLink_distance_sensor_message,
    mav.MAVLink_extended_sys_state_message,
    mav.MAVLink_statustext_message,
    mav.MAVLink_sys_status_message,
    mav.MAVLink_command_ack_message,
    mav.MAVLink_param_value_message,
    mav.MAVLink_sim_state_message,
    mav.MAVLink_named_value_float_message,
    mav.MAVLink_home_position_message,
    mav.MAVLink_camera_trigger_message,
    mav.MAVLink_data_transmission_handshake_message,
    mav.MAVLink_encapsulated_data_message,
)
"""What a vehicle sends a ground station."""


@dataclass(frozen=True, slots=True)
class FieldSpec:
    name: str
    kind: str  # a C type name as pymavlink gives it ("float", "uint16_t", "char", ...)
    length: int  # array length (0 or 1: a scalar; char arrays are bytes of this length)


def field_specs(cls: type) -> list[FieldSpec]:
    """The fields of a pymavlink message class, in constructor order."""
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))  # type: ignore[attr-defined]
    kinds = dict(zip(cls.fieldnames, cls.fieldtypes, strict=True))  # type: ignore[attr-defined]
    return [FieldSpec(n, kinds[n], lengths[n]) for n in cls.fieldnames]  # type: ignore[attr-defined]


def pack(cls: type, values: Sequence[Any], sysid: int = 255, compid: int = 190) -> bytes:
    """A valid-CRC MAVLink 2 frame of ``cls(*values)`` from ``sysid``/``compid``."""
    encoder = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    return bytes(cls(*values).pack(encoder))


# -- SITL ------------------------------------------------------------------------------------


@functools.cache
def _sitl_settings() -> Any:
    from core.settings import load_settings

    return load_settings(overrides={"camera.enabled": False, "clock.mode": "lockstep"})


class SitlTarget:
    """A fresh lock-step SITL (no camera) whose endpoint is fed datagrams directly."""

    def __init__(self) -> None:
        from sitl.app import SitlApp
        from sitl.clock import LockstepClock
        from sitl.mavlink.transports import open_transport

        settings = _sitl_settings()  # SitlApp copies it
        self.transport = open_transport("udpout://127.0.0.1:9")  # replies go nowhere
        self.app = SitlApp(settings, transports=[self.transport], clock=LockstepClock())

    def feed(self, datagrams: Sequence[bytes], ticks: int = 1) -> None:
        from sitl.mavlink.endpoint import Inbound
        from sitl.mavlink.transports import Chunk

        link = self.app.endpoint.links[0]
        peer = ("127.0.0.1", 45000)
        for data in datagrams:
            for msg in link.decode(Chunk(peer, data, datagram=True)):
                self.app.router.handle(Inbound(msg, link, peer))
        for _ in range(ticks):
            self.app.tick()
        truth = self.app.vehicle.truth
        assert np.all(np.isfinite(truth.pos_m)) and np.all(np.isfinite(truth.vel_m_s)), truth

    def close(self) -> None:
        self.app.close()


def sitl_receive(datagrams: Sequence[bytes]) -> None:
    target = SitlTarget()
    try:
        target.feed(datagrams)
    finally:
        target.close()


# -- GCS -------------------------------------------------------------------------------------


def gcs_receive(datagrams: Sequence[bytes]) -> None:
    """A real GCS connection (udpin on loopback) handed the datagrams as if received; every
    accepted message goes through the telemetry conversions and the frame reassembler."""
    asyncio.run(_gcs_receive(datagrams))


_CONVERSIONS: dict[str, str] = {
    "ALTITUDE": "altitude_from_altitude",
    "LOCAL_POSITION_NED": "local_position",
    "ATTITUDE": "attitude",
    "HIGHRES_IMU": "imu",
    "DISTANCE_SENSOR": "distance_sensor",
    "EXTENDED_SYS_STATE": "landed_state",
    "STATUSTEXT": "status_text",
    "HEARTBEAT": "vehicle_status",
}


async def _gcs_receive(datagrams: Sequence[bytes]) -> None:
    from gcs.frames.reassembler import FrameReassembler
    from gcs.link import telemetry
    from gcs.link.connection import IMAGE_MESSAGES, MavlinkConnection

    conn = await MavlinkConnection.open(
        "udpin://127.0.0.1:0",
        heartbeat=False,
        target_system=1,
        target_component=1,
        own_system=255,
        own_component=190,
    )
    frames = FrameReassembler()
    seen: list[Any] = []
    for cls in GCS_INPUT:
        conn.bus.add_listener(cls.msgname, seen.append)  # type: ignore[attr-defined]
    try:
        for data in datagrams:
            conn._on_data(data, ("127.0.0.1", 45000))
        assert conn.bus.listener_errors == 0
        for msg in seen:
            kind = msg.get_type()
            if kind in _CONVERSIONS:
                getattr(telemetry, _CONVERSIONS[kind])(msg)
            elif kind == "LOCAL_POSITION_NED":
                telemetry.vertical_speed(msg)
            if kind in IMAGE_MESSAGES:
                frames.feed(msg, 0.0)
                assert frames.buffered_bytes <= frames.max_size_bytes
    finally:
        await conn.close()


# -- frames, config, logs --------------------------------------------------------------------


@dataclass
class FakeImageMessage:
    """An image-protocol message with arbitrary (even ill-typed) field values, as a buggy or
    hostile decoder might hand over."""

    kind: str
    fields: dict[str, Any]

    def get_type(self) -> str:
        return self.kind

    def __getattr__(self, name: str) -> Any:
        try:
            return self.__dict__["fields"][name]
        except KeyError:
            raise AttributeError(name) from None


def reassemble(messages: Sequence[Any]) -> int:
    """Feed image-protocol messages; returns the frames completed (each checked)."""
    from gcs.frames.reassembler import FrameReassembler

    r = FrameReassembler(max_size_bytes=64 * 1024)
    done = 0
    for i, msg in enumerate(messages):
        frame = r.feed(msg, 0.01 * i)
        assert r.buffered_bytes <= r.max_size_bytes
        if frame is not None:
            assert frame.image.ndim in (2, 3) and frame.image.size > 0
            done += 1
    return done


def config_file(content: bytes) -> None:
    """A file as a configuration file: valid settings or a ConfigError."""
    from core.settings import load_settings

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "config.yaml"
        path.write_bytes(content)
        load_settings(path)


def config_mapping(data: Any) -> None:
    from core.settings import parse_settings

    parse_settings(data)


def log_file(content: bytes, suffix: str) -> None:
    """A file as a flight log (.csv, .tlog, .ulg): a contract log or a clear error."""
    from simgap.logs import load_log

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / f"flight{suffix}"
        path.write_bytes(content)
        log = load_log(path)
        n = len(log["t"])
        assert n >= 2 and np.all(np.diff(log["t"]) > 0.0)


def clear_errors() -> tuple[type[BaseException], ...]:
    """The documented errors of the targets above."""
    from core.settings import ConfigError
    from simgap.logs import LogFormatError, MissingColumnsError

    return (ConfigError, LogFormatError, MissingColumnsError)
