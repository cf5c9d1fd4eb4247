"""Unit tests of the SITL's MAVLink pieces that need no sockets: URLs, frames, parameter
encoding, stream scheduling, setpoint decoding, mode encodings, settings validation."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav

from core.mavlink import frames
from core.mavlink.encodings import CopterMode
from core.mavlink.urls import LinkUrlError, parse_url
from core.settings import ConfigError, parse_settings
from sitl.mavlink import px4
from sitl.mavlink.endpoint import Counters, Link
from sitl.mavlink.params import Param, ParamTable, decode_value, encode_value
from sitl.mavlink.setpoints import decode_velocity_setpoint
from sitl.mavlink.streams import StreamScheduler
from sitl.mavlink.transports import Chunk
from sitl.state import quat_to_euler

# -- URLs ----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("url", "scheme", "host", "port"),
    [
        ("udpout://127.0.0.1:14540", "udpout", "127.0.0.1", 14540),
        ("udpin://0.0.0.0:14550", "udpin", "0.0.0.0", 14550),
        ("udp://:14540", "udpin", "0.0.0.0", 14540),
        ("udpin:0.0.0.0:0", "udpin", "0.0.0.0", 0),
        ("tcpin://0.0.0.0:5760", "tcpin", "0.0.0.0", 5760),
        ("tcpout://localhost:5760", "tcpout", "localhost", 5760),
        ("tcp:127.0.0.1:5760", "tcpout", "127.0.0.1", 5760),
    ],
)
def test_socket_urls_parse(url: str, scheme: str, host: str, port: int) -> None:
    spec = parse_url(url)
    assert (spec.scheme, spec.host, spec.port) == (scheme, host, port)


def test_serial_url_parses_path_and_baud() -> None:
    spec = parse_url("serial:///dev/ttyUSB0:57600")
    assert (spec.scheme, spec.device, spec.baud) == ("serial", "/dev/ttyUSB0", 57600)


@pytest.mark.parametrize(
    ("url", "says"),
    [
        ("http://x:1", "unknown connection URL"),
        ("udpout://127.0.0.1", "missing ':PORT'"),
        ("udpout://127.0.0.1:abc", "not a number"),
        ("udpout://127.0.0.1:70000", "out of range"),
        ("udpout://0.0.0.0:14540", "needs a destination host"),
        ("tcpout://:5760", "needs a destination host"),
        ("serial:///dev/ttyUSB0:12345", "baud 12345 not supported"),
        ("serial://ttyUSB0:57600", "absolute device path"),
    ],
)
def test_bad_urls_say_why(url: str, says: str) -> None:
    with pytest.raises(LinkUrlError, match=says):
        parse_url(url)


# -- settings -----------------------------------------------------------------------------------


@pytest.mark.parametrize("key", ["system_id", "component_id"])
@pytest.mark.parametrize("value", [0, 255])
def test_ids_0_and_255_are_rejected(key: str, value: int) -> None:
    with pytest.raises(ConfigError, match=re.escape(f"autopilot.{key}")):
        parse_settings({"autopilot": {key: value}})


def test_unknown_stream_and_bad_url_are_rejected_by_the_config() -> None:
    with pytest.raises(ConfigError, match="cannot stream BATTERY_STATUS"):
        parse_settings({"autopilot": {"stream_rates_hz": {"BATTERY_STATUS": 5}}})
    with pytest.raises(ConfigError, match=re.escape("autopilot.urls")):
        parse_settings({"autopilot": {"urls": ["udpout://127.0.0.1"]}})


# -- frames -----------------------------------------------------------------------------------


def test_world_ned_vectors_and_yaw() -> None:
    up_left_forward = np.array([1.0, 2.0, 3.0])  # 1 m forward, 2 m left, 3 m up
    assert np.allclose(frames.world_to_ned(up_left_forward), [1.0, -2.0, -3.0])
    assert np.allclose(frames.ned_to_world(frames.world_to_ned(up_left_forward)), up_left_forward)
    # A body turned 30 deg to the left (counter-clockwise seen from above) has NED yaw -30 deg.
    yaw = math.radians(30.0)
    q = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
    roll, pitch, yaw_ned = quat_to_euler(frames.quat_to_ned(q))
    assert (roll, pitch) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert yaw_ned == pytest.approx(-yaw)


def test_nose_down_pitch_is_negative_in_both_frames_conventions() -> None:
    # Nose down in FLU is a positive rotation about y (left); in FRD it is a negative pitch.
    pitch = math.radians(10.0)
    q_flu = np.array([math.cos(pitch / 2), 0.0, math.sin(pitch / 2), 0.0])
    nose_world = frames.ned_to_world(np.array([1.0, 0.0, 0.0]))  # body x in world at rest
    r = _rot(q_flu)
    assert (r @ nose_world)[2] < 0.0  # the nose points down
    _, pitch_ned, _ = quat_to_euler(frames.quat_to_ned(q_flu))
    assert pitch_ned == pytest.approx(-pitch)


def _rot(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_geodetic_round_trip_is_centimetre_exact() -> None:
    home = frames.GeoPoint(47.397742, 8.545594, 488.0)
    pos = np.array([3.2, -1.7, 1.25])
    geo = frames.world_to_geodetic(pos, home)
    assert geo.lat_deg > home.lat_deg  # forward = north
    assert geo.lon_deg > home.lon_deg  # right (negative y) = east
    assert geo.alt_amsl_m == pytest.approx(489.25)
    assert np.allclose(frames.geodetic_to_world(geo, home), pos, atol=1e-6)


# -- parameters -------------------------------------------------------------------------------


@pytest.mark.parametrize("encoding", ["bytewise", "c_cast"])
@pytest.mark.parametrize("value", [0, 4, -7, 123456])
def test_integer_parameter_encodings_round_trip(encoding: str, value: int) -> None:
    raw = encode_value(value, True, encoding)  # type: ignore[arg-type]
    assert decode_value(raw, True, encoding) == value  # type: ignore[arg-type]


def test_bytewise_encoding_is_the_int32_bit_pattern() -> None:
    # 4 as int32 bytes read as float32 is a denormal, not 4.0 (how PX4 sends integers).
    assert encode_value(4, True, "bytewise") == pytest.approx(5.605e-45, rel=1e-3)
    assert encode_value(4, True, "c_cast") == 4.0


def test_param_table_refuses_out_of_range_and_keeps_value() -> None:
    box = {"v": 1.0}

    def write(x: float) -> str | None:
        box["v"] = x
        return None

    table = ParamTable([Param("COM_OF_LOSS_T", lambda: box["v"], write, 0.01, 60.0)], "bytewise")
    value, reason = table.set("COM_OF_LOSS_T", 100.0)
    assert reason is not None and "outside" in reason
    assert value is not None and value.param_value == 1.0
    value, reason = table.set("COM_OF_LOSS_T", 0.5)
    assert reason is None and box["v"] == 0.5 and value.param_value == 0.5
    assert table.set("NO_SUCH_PARAM", 1.0) == (None, "unknown parameter NO_SUCH_PARAM")


def test_param_names_longer_than_16_are_rejected() -> None:
    with pytest.raises(ValueError, match="16"):
        Param("A_VERY_LONG_PARAMETER", lambda: 0.0, lambda x: None, 0, 1)


# -- streams ------------------------------------------------------------------------------------


def test_scheduler_rates_interval_changes_and_no_burst() -> None:
    att, hb = mav.MAVLINK_MSG_ID_ATTITUDE, mav.MAVLINK_MSG_ID_HEARTBEAT
    s = StreamScheduler({att: 50.0, hb: 1.0})
    sent = [m for k in range(1000) for m in s.due(k * 0.001)]
    assert sent.count(att) == 50 and sent.count(hb) == 1
    assert s.set_interval_us(att, 100_000, 1.0)  # 10 Hz
    assert s.interval_us(att) == 100_000
    sent = [m for k in range(1000) for m in s.due(1.0 + k * 0.001)]
    assert sent.count(att) == 10
    assert s.set_interval_us(att, -1, 2.0)
    assert s.interval_us(att) == -1
    assert att not in [m for k in range(100) for m in s.due(2.0 + k * 0.01)]
    assert s.set_interval_us(att, 0, 3.0)  # back to the default
    assert s.interval_us(att) == 20_000
    assert s.due(10.0).count(att) == 1  # a late caller gets one message, not a burst
    assert not s.set_interval_us(mav.MAVLINK_MSG_ID_BATTERY_STATUS, 1000, 3.0)


# -- setpoints ----------------------------------------------------------------------------------


def _sp(mask: int, frame: int, v=(0.3, -0.2, -0.1), yaw=0.5, yaw_rate=0.25):
    return mav.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, frame, mask, 0, 0, 0, *v, 0, 0, 0, yaw, yaw_rate
    )


def test_velocity_only_local_ned_maps_to_z_up() -> None:
    t = decode_velocity_setpoint(_sp(3527, mav.MAV_FRAME_LOCAL_NED), 2.0, heading_rad=1.0)
    assert not isinstance(t, str)
    assert t.vel_m_s == pytest.approx((0.3, 0.2, 0.1))  # north, west(-east), up(-down)
    assert t.yaw_rad is None and t.yaw_rate_rad_s is None and t.t_s == 2.0


def test_yaw_and_yaw_rate_variants() -> None:
    with_yaw = decode_velocity_setpoint(_sp(2503, mav.MAV_FRAME_LOCAL_NED), 0.0, 0.0)
    with_rate = decode_velocity_setpoint(_sp(1479, mav.MAV_FRAME_LOCAL_NED), 0.0, 0.0)
    assert not isinstance(with_yaw, str) and not isinstance(with_rate, str)
    assert with_yaw.yaw_rad == pytest.approx(-0.5) and with_yaw.yaw_rate_rad_s is None
    assert with_rate.yaw_rate_rad_s == pytest.approx(-0.25) and with_rate.yaw_rad is None


def test_body_frame_velocity_is_rotated_by_heading() -> None:
    # Facing left (+90 deg in the world), "forward" in the body frame is world +y.
    t = decode_velocity_setpoint(
        _sp(3527, mav.MAV_FRAME_BODY_NED, v=(1.0, 0.0, 0.0)), 0.0, heading_rad=math.pi / 2
    )
    assert not isinstance(t, str)
    assert t.vel_m_s == pytest.approx((0.0, 1.0, 0.0), abs=1e-12)
    right = decode_velocity_setpoint(
        _sp(3527, mav.MAV_FRAME_BODY_OFFSET_NED, v=(0.0, 1.0, 0.0)), 0.0, heading_rad=0.0
    )
    assert not isinstance(right, str) and right.vel_m_s == pytest.approx((0.0, -1.0, 0.0))


@pytest.mark.parametrize(
    ("mask", "frame", "says"),
    [
        (0b110111111000, mav.MAV_FRAME_LOCAL_NED, "Position setpoints not supported"),
        (3527 | 0b111000, mav.MAV_FRAME_LOCAL_NED, "without velocity"),
        (3527 & ~0b111000000, mav.MAV_FRAME_LOCAL_NED, "Acceleration"),
        (3527, mav.MAV_FRAME_GLOBAL, "frame 0 not supported"),
    ],
)
def test_unflyable_setpoints_say_why(mask: int, frame: int, says: str) -> None:
    reason = decode_velocity_setpoint(_sp(mask, frame), 0.0, 0.0)
    assert isinstance(reason, str) and says in reason


# -- mode encodings -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("mode", "pymavlink_name"),
    [
        (px4.HOLD, "LOITER"),
        (px4.TAKEOFF, "TAKEOFF"),
        (px4.LAND, "LAND"),
        (px4.OFFBOARD, "OFFBOARD"),
        (px4.POSCTL, "POSCTL"),
        (px4.ALTCTL, "ALTCTL"),
    ],
)
def test_px4_custom_mode_matches_pymavlink_decoder(mode: px4.Mode, pymavlink_name: str) -> None:
    word = px4.custom_mode(mode)
    assert mavutil.interpret_px4_mode(0, word) == pymavlink_name
    assert px4.decode_custom_mode(word) == mode
    _base, main, sub = mavutil.px4_map[pymavlink_name]
    assert (main, sub) == mode


def test_ardupilot_mode_numbers_match_pymavlink_table() -> None:
    for mode in CopterMode:
        assert mavutil.mode_mapping_acm[mode] == mode.name
    assert (CopterMode.GUIDED, CopterMode.LAND, CopterMode.LOITER) == (4, 9, 5)


# -- command line -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--sysid", "0"], "autopilot.system_id"),
        (["--compid", "255"], "autopilot.component_id"),
        (["--url", "udpout://127.0.0.1"], "missing ':PORT'"),
        (["--speed", "0"], "clock.speed_factor"),
    ],
)
def test_cli_rejects_bad_options_with_exit_code_2(
    argv: list[str], says: str, capsys: pytest.CaptureFixture[str]
) -> None:
    from sitl.cli import main

    assert main(argv) == 2
    assert says in capsys.readouterr().err


# -- decoding never raises ---------------------------------------------------------------------


class _NullTransport:
    def learn_peer(self, stream: object) -> None:
        """Peers are irrelevant here."""


@given(st.lists(st.binary(max_size=400), max_size=8), st.booleans())
@settings(max_examples=150, deadline=None)
def test_decoding_arbitrary_bytes_never_raises(chunks: list[bytes], datagram: bool) -> None:
    counters = Counters()
    link = Link(_NullTransport(), 1, 1, StreamScheduler({}), counters)  # type: ignore[arg-type]
    good = bytes(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav.MAVLink(None, 255, 190)))
    for data in chunks:
        link.decode(Chunk("peer", data, datagram))
    # after any garbage, a datagram with a valid frame still decodes
    got = link.decode(Chunk("peer", good, True))
    assert [m.get_type() for m in got] == ["HEARTBEAT"] or not datagram
