"""sitl --ardupilot-json without the firmware: a FIRMWARE STAND-IN
(tests/support/firmware_standin.py) speaks the servo-packet side over real UDP; the companion
link is read on a real UDP socket."""

from __future__ import annotations

import contextlib
import math
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mav

from core.settings import load_settings
from sitl.ardupilot_json.app import build_server
from sitl.ardupilot_json.motors import PwmThrustCurve, thrust_fractions
from sitl.ardupilot_json.server import JsonPhysicsServer
from sitl.ardupilot_json.servo_packet import (
    MAGIC_16,
    MAGIC_32,
    ServoPacketError,
    encode_servo_packet,
    parse_servo_packet,
)
from sitl.firmware.home import home_of, parse_home
from sitl.firmware.quad_x import ROTOR_OF_MOTOR
from tests.support.firmware_standin import FirmwareStandIn

RATE_HZ = 1200


def hover_pwm(curve: PwmThrustCurve, fraction: float) -> int:
    """The PWM [us] at which one rotor gives ``fraction`` of its maximum thrust."""
    e = curve.expo
    a = ((e - 1.0) + math.sqrt((1.0 - e) ** 2 + 4.0 * e * fraction)) / (2.0 * e)
    norm = curve.spin_min + a * (curve.spin_max - curve.spin_min)
    return round(curve.pwm_min_us + norm * (curve.pwm_max_us - curve.pwm_min_us))


def make_server(overrides: dict | None = None, camera_url: str | None = None) -> JsonPhysicsServer:
    s = load_settings(None, {"camera.enabled": False, **(overrides or {})})
    return build_server(s, 3, ("127.0.0.1", 0), camera_url, home_of(s))


@pytest.fixture
def served() -> Iterator[tuple[JsonPhysicsServer, FirmwareStandIn]]:
    server = make_server({"altimeter.fault.name": "none"})
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    fw = FirmwareStandIn(server.address, RATE_HZ)
    yield server, fw
    server.stop()
    thread.join(timeout=5)
    server.close()
    fw.close()


def test_servo_packets_16_and_32_channels_parse_and_bad_ones_are_refused() -> None:
    p16 = parse_servo_packet(encode_servo_packet(1200, 7, [1500] * 16))
    p32 = parse_servo_packet(encode_servo_packet(400, 2**32 - 1, list(range(1000, 1032))))
    assert (p16.frame_rate_hz, p16.frame_count, p16.pwm_us) == (1200, 7, (1500,) * 16)
    assert p32.frame_count == 2**32 - 1 and p32.pwm_us[31] == 1031
    good = encode_servo_packet(1200, 1, [1000] * 16)
    with pytest.raises(ServoPacketError, match="magic"):
        parse_servo_packet(b"\x00\x00" + good[2:])
    with pytest.raises(ServoPacketError, match="want"):
        parse_servo_packet(good[:-2])
    with pytest.raises(ServoPacketError, match="frame_rate 0"):
        parse_servo_packet(encode_servo_packet(0, 1, [1000] * 16))
    assert MAGIC_16 != MAGIC_32


def test_quad_x_servo_order_reaches_the_matching_rotor() -> None:
    curve = PwmThrustCurve()
    # Servo 1 = front-right (project rotor 3), 2 = rear-left (1), 3 = front-left (0),
    # 4 = rear-right (2); only the driven rotor gets thrust.
    for servo, rotor in enumerate(ROTOR_OF_MOTOR):
        pwm = [1000] * 4
        pwm[servo] = 2000
        cmd = thrust_fractions(pwm, curve)
        assert cmd[rotor] == pytest.approx(1.0) and sum(cmd) == pytest.approx(1.0)
    assert curve.thrust_fraction(1100) == 0.0  # armed spin below MOT_SPIN_MIN: no thrust
    assert curve.thrust_fraction(hover_pwm(curve, 0.4)) == pytest.approx(0.4, abs=0.002)


@pytest.mark.parametrize(
    ("raised", "axis", "sign"),
    [
        ((0, 1), 2, +1.0),  # CCW motors 1, 2 faster: yaw right (FRD yaw rate > 0)
        ((0, 3), 0, -1.0),  # right motors 1, 4 faster: roll left
        ((0, 2), 1, +1.0),  # front motors 1, 3 faster: pitch up
    ],
)
def test_motor_differences_turn_the_body_as_arducopter_expects(
    served: tuple[JsonPhysicsServer, FirmwareStandIn],
    raised: tuple[int, int],
    axis: int,
    sign: float,
) -> None:
    _, fw = served
    base = hover_pwm(PwmThrustCurve(), 0.45)  # a little above hover: off the floor
    for _ in range(240):
        state = fw.frame([base] * 4)
    assert -state["position"][2] > 0.05
    pwm = [base] * 4
    for s in raised:
        pwm[s] += 60
    for _ in range(60):
        state = fw.frame(pwm)
    assert sign * state["imu"]["gyro"][axis] > 0.05  # gyro noise is 0.002 rad/s


def test_reply_is_compact_json_and_hover_thrust_holds_the_weight(
    served: tuple[JsonPhysicsServer, FirmwareStandIn],
) -> None:
    server, fw = served
    fw.send([1000] * 4)
    raw, state = fw.receive()
    assert raw.startswith(b"\n{") and raw.endswith(b"}\n") and b" " not in raw
    assert set(state) == {"timestamp", "imu", "position", "velocity", "quaternion", "rng_1"}
    assert state["timestamp"] == pytest.approx(1.0 / RATE_HZ)
    assert state["imu"]["accel_body"][2] == pytest.approx(-9.81, abs=0.3)  # at rest, FRD
    assert server.sequencer.physics.hover_throttle == pytest.approx(0.4)
    fw.frame_count = 1
    hover = hover_pwm(PwmThrustCurve(), 0.4)
    while -state["position"][2] < 1.0:  # climb out of ground effect
        state = fw.frame([hover + 100] * 4)
    vz = state["velocity"][2]
    for _ in range(600):
        state = fw.frame([hover] * 4)
    assert -state["position"][2] > 1.0
    assert abs(state["velocity"][2] - vz) < 0.1  # no acceleration over 0.5 s at hover PWM


def test_lockstep_duplicates_lost_frames_and_firmware_restart(
    served: tuple[JsonPhysicsServer, FirmwareStandIn],
) -> None:
    server, fw = served
    for _ in range(10):
        last = fw.frame([1000] * 4)
    fw.send([1000] * 4, frame_count=9)  # the firmware resends frame 9: same reply, no step
    _, again = fw.receive()
    assert again == last
    after_gap = fw.frame([1000] * 4, frame_count=15)  # frames 10..14 lost
    assert after_gap["timestamp"] == pytest.approx(11.0 / RATE_HZ)
    restarted = fw.frame([1000] * 4, frame_count=0)  # firmware restart: counter goes back
    assert restarted["timestamp"] == pytest.approx(1.0 / RATE_HZ)
    stats = server.sequencer.stats
    assert (stats.duplicates, stats.lost, stats.resets, stats.frames) == (1, 5, 1, 12)
    fw.sock.sendto(b"garbage", server.address)
    fw.frame([1000] * 4, frame_count=1)
    assert server.sequencer.stats.bad_packets == 1


def test_same_seed_same_replies() -> None:
    lines = []
    for _ in range(2):
        server = make_server()
        physics = server.sequencer.physics
        physics.reset(RATE_HZ)
        for _ in range(50):
            physics.step([1500] * 4)
        lines.append(physics.reply_line())
        server.close()
    assert lines[0] == lines[1]


def drain(sock: socket.socket, parser: Any) -> list[Any]:
    """Every MAVLink message waiting on a non-blocking UDP socket."""
    out: list[Any] = []
    with contextlib.suppress(BlockingIOError):
        while True:
            out += parser.parse_buffer(sock.recv(65536)) or []
    return out


def test_rangefinder_carries_the_fault_and_the_companion_link_its_truth() -> None:
    from pymavlink import mavutil

    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(("127.0.0.1", 0))
    listener.setblocking(False)
    port = listener.getsockname()[1]
    fault = {
        "altimeter.fault.name": "scheduled",
        "altimeter.fault.params": {"windows_s": [[0.2, 0.6]], "low_m": 0.15, "high_m": 0.15},
        "altimeter.noise_m": 0.0,
        "camera.enabled": True,
    }
    server = make_server(fault, camera_url=f"udpout://127.0.0.1:{port}")
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    fw = FirmwareStandIn(server.address, RATE_HZ)
    parser = mavutil.mavlink.MAVLink(None)
    received: list = []
    ranges = []
    try:
        for _ in range(int(0.8 * RATE_HZ)):
            state = fw.frame([1000] * 4)
            ranges.append((state["timestamp"], state["rng_1"], -state["position"][2]))
            received += drain(listener, parser)
        time.sleep(0.2)
        received += drain(listener, parser)
    finally:
        server.stop()
        thread.join(timeout=5)
        server.close()
        fw.close()
        listener.close()
    in_window = [r - h for t, r, h in ranges if 0.25 < t < 0.55]
    outside = [r - h for t, r, h in ranges if t > 0.65]
    assert min(in_window) == pytest.approx(0.15, abs=1e-3)
    assert max(abs(d) for d in outside) < 1e-3
    by_type: dict[str, list] = {}
    for m in received:
        by_type.setdefault(m.get_type(), []).append(m)
    hb = by_type["HEARTBEAT"][0]
    assert hb.type == mav.MAV_TYPE_CAMERA and hb.get_srcComponent() == 100
    assert hb.get_srcSystem() == 1
    deltas = [m.value for m in by_type["NAMED_VALUE_FLOAT"] if m.name == "ALT_DELTA"]
    assert max(deltas) == pytest.approx(0.15) and min(deltas) == 0.0
    assert len(by_type["SIM_STATE"]) >= 15
    assert len(by_type["CAMERA_TRIGGER"]) >= 10  # 15 Hz over 0.8 s
    hs = by_type["DATA_TRANSMISSION_HANDSHAKE"][0]
    assert (hs.width, hs.height) == (320, 240)
    assert len(by_type["ENCAPSULATED_DATA"]) >= 10 * hs.packets


def test_home_argument_is_checked() -> None:
    assert parse_home("47.1,8.5,488,0").alt_amsl_m == 488.0
    for bad in ("47.1,8.5", "a,b,c", "91,0,0"):
        with pytest.raises(ValueError, match="--home"):
            parse_home(bad)


def test_baro_target_sets_sim_baro_glitch_on_change_only() -> None:
    from pymavlink import mavutil

    from sitl.ardupilot_json.baro_glitch import MIN_PERIOD_S, BaroGlitch

    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    server.settimeout(5.0)
    glitch = BaroGlitch(f"tcpout://127.0.0.1:{server.getsockname()[1]}")
    conn, _ = server.accept()
    conn.settimeout(0.5)
    try:
        glitch.update(0.0, 0.0)  # connects; the first value may go before the socket is up
        time.sleep(0.1)
        t = 0.0
        for delta in (0.10, 0.1005, 0.10, 0.12, -0.05):
            t += MIN_PERIOD_S
            glitch.update(t, delta)
        glitch.update(t + 0.001, 0.3)  # too soon after the last send: held back
        parser = mavutil.mavlink.MAVLink(None)
        msgs: list[Any] = []
        with contextlib.suppress(TimeoutError):
            while True:
                msgs += parser.parse_buffer(conn.recv(65536)) or []
    finally:
        glitch.close()
        conn.close()
        server.close()
    sets = [m for m in msgs if m.get_type() == "PARAM_SET"]
    assert all(m.param_id == "SIM_BARO_GLITCH" and m.target_system == 1 for m in sets)
    values = [round(m.param_value, 4) for m in sets]
    assert values[-3:] == [0.10, 0.12, -0.05]  # 0.1005 and 0.10 are within the resolution
