"""Property tests of the MAVLink receive paths of the SITL and of the GCS: random bytes,
truncated and corrupted frames, and valid-CRC messages with absurd field values (NaN, inf,
float32 extremes, integer limits, a handshake claiming 65535 packets) never crash either side,
never make the simulated vehicle's state non-finite, and keep the image buffer bounded."""

from __future__ import annotations

import math
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mav

from lab.reliability.fuzz_targets import (
    ABSURD_FLOATS,
    FLOAT_TYPES,
    GCS_INPUT,
    INT_RANGES,
    VEHICLE_INPUT,
    field_specs,
    gcs_receive,
    pack,
    sitl_receive,
)
from tests.support.fuzz_settings import FUZZ

pytestmark = pytest.mark.e2e  # a flight or a whole pipeline: not the fast subset

SITL_COMMANDS = (400, 22, 21, 176, 512, 520, 511, 510, 178, 179)
"""ARM, TAKEOFF, LAND, DO_SET_MODE, REQUEST_MESSAGE, CAPABILITIES, SET/GET_MESSAGE_INTERVAL,
and two the vehicle does not support."""
BIASED = {
    "target_system": st.sampled_from([0, 1, 1, 1, 2, 255]),
    "target_component": st.sampled_from([0, 1, 1, 190]),
    "command": st.sampled_from(SITL_COMMANDS) | st.integers(0, 65535),
    "packets": st.sampled_from([0, 1, 65535]) | st.integers(0, 65535),
    "size": st.sampled_from([0, 1, 2**32 - 1]) | st.integers(0, 2**32 - 1),
    "payload": st.sampled_from([0, 1, 253, 255]),
    "type": st.sampled_from([0, 0, 1, 255]),
}


def scalar(kind: str) -> st.SearchStrategy[Any]:
    if kind in FLOAT_TYPES:
        width = 32 if kind == "float" else 64
        return st.sampled_from(ABSURD_FLOATS) | st.floats(width=width)
    lo, hi = INT_RANGES[kind]
    return st.sampled_from([lo, hi, 0, 1]) | st.integers(lo, hi)


def field_values(cls: type) -> st.SearchStrategy[list[Any]]:
    parts = []
    for f in field_specs(cls):
        if f.kind == "char":
            parts.append(st.binary(max_size=f.length))
        elif f.length > 1:
            parts.append(st.lists(scalar(f.kind), min_size=f.length, max_size=f.length))
        else:
            parts.append(BIASED.get(f.name, scalar(f.kind)))
    return st.tuples(*parts).map(list)


def frames(classes: tuple[type, ...], sysid: int, compid: int) -> st.SearchStrategy[bytes]:
    """Valid-CRC frames of the given message types, from ``sysid``/``compid`` (or others)."""
    sender = st.sampled_from([(sysid, compid), (sysid, compid), (7, 1), (sysid, 99)])
    return st.sampled_from(classes).flatmap(
        lambda cls: st.tuples(field_values(cls), sender).map(lambda v: pack(cls, v[0], *v[1]))
    )


def mutated(frame: st.SearchStrategy[bytes]) -> st.SearchStrategy[bytes]:
    """A frame truncated, with a byte changed, or two frames in one datagram."""
    return st.one_of(
        st.tuples(frame, st.integers(0, 300)).map(lambda t: t[0][: t[1]]),
        st.tuples(frame, st.integers(0, 300), st.integers(1, 255)).map(
            lambda t: _flip(t[0], t[1], t[2])
        ),
        st.tuples(frame, frame).map(lambda t: t[0] + t[1]),
    )


def _flip(data: bytes, at: int, xor: int) -> bytes:
    b = bytearray(data)
    b[at % len(b)] ^= xor
    return bytes(b)


def datagrams(classes: tuple[type, ...], sysid: int, compid: int) -> st.SearchStrategy[bytes]:
    frame = frames(classes, sysid, compid)
    return st.one_of(st.binary(max_size=300), frame, frame, mutated(frame))


@FUZZ
@given(st.lists(datagrams(VEHICLE_INPUT, 255, 190), max_size=12))
def test_sitl_receive_path_never_crashes(batch: list[bytes]) -> None:
    sitl_receive(batch)


@FUZZ
@given(st.lists(datagrams(GCS_INPUT, 1, 1), max_size=12))
def test_gcs_receive_path_never_crashes(batch: list[bytes]) -> None:
    gcs_receive(batch)


def test_absurd_setpoints_never_reach_the_physics() -> None:
    """The classic: NaN/inf velocity setpoints in OFFBOARD (targeted, not random)."""
    from lab.reliability.fuzz_targets import SitlTarget

    t = SitlTarget()
    try:
        arm = pack(mav.MAVLink_command_long_message, [1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0])
        nan = math.nan
        takeoff = [1, 1, 22, 0, 0, 0, 0, nan, nan, nan, nan]
        t.feed([arm, pack(mav.MAVLink_command_long_message, takeoff)], ticks=300)
        for value in ABSURD_FLOATS:
            sp = [0, 1, 1, 1, 3527, 0, 0, 0, value, -value, value, 0, 0, 0, 0, 0]
            t.feed([pack(mav.MAVLink_set_position_target_local_ned_message, sp)] * 20, ticks=5)
        offboard = [1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0]
        t.feed([pack(mav.MAVLink_command_long_message, offboard)], ticks=200)
        assert t.app.endpoint.counters.rejected_setpoints > 0
    finally:
        t.close()
