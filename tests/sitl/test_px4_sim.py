"""sitl --px4-sim without the firmware: the sensor messages from known states (units, frames),
actuator controls -> rotors, and lock-step over real TCP against a PX4 STAND-IN
(tests/support/px4_standin.py)."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from core.mavlink.frames import EARTH_RADIUS_M, GeoPoint
from core.settings import load_settings
from sitl.firmware.home import home_of
from sitl.firmware.physics import FirmwarePhysics
from sitl.firmware.quad_x import ROTOR_OF_MOTOR
from sitl.px4_sim.actuators import decode_controls, thrust_fraction
from sitl.px4_sim.app import build_server
from sitl.px4_sim.lockstep import GPS_EVERY, MAG_BARO_EVERY, Px4Stepper
from sitl.px4_sim.magnetic import DEFAULT_HOME_FIELD, EarthField, parse_field
from sitl.px4_sim.sensors import distance_sensor, hil_gps, mag_body_frd
from sitl.px4_sim.server import Px4SimServer
from tests.support.px4_standin import Px4StandIn

HOVER = 0.4  # physics: weight / (4 T_max) = 1 / thrust_to_weight


def settings(overrides: dict | None = None):  # type: ignore[no-untyped-def]
    return load_settings(None, {"camera.enabled": False, **(overrides or {})})


def stepper(overrides: dict | None = None, target: str = "baro") -> Px4Stepper:
    s = settings(overrides)
    st = Px4Stepper(FirmwarePhysics(s, 3, target), home_of(s), DEFAULT_HOME_FIELD)  # type: ignore[arg-type]
    st.reset()
    return st


def controls(motors: list[float], armed: bool = True, time_usec: int = 0):  # type: ignore[no-untyped-def]
    mode = 129 if armed else 1
    return mav.MAVLink_hil_actuator_controls_message(
        time_usec, motors + [0.0] * (16 - len(motors)), mode, 1
    )


def test_hil_sensor_at_rest_reads_gravity_field_and_pressure_in_px4_units() -> None:
    st = stepper({"altimeter.fault.name": "none"})
    msgs = []
    for _ in range(MAG_BARO_EVERY):
        msgs = st.advance()
    sensor = msgs[0]
    assert sensor.get_type() == "HIL_SENSOR" and sensor.id == 0
    assert sensor.time_usec == MAG_BARO_EVERY * 4000
    assert sensor.fields_updated == 0x7 | 0x38 | 0x1C0 | 0x1A00
    assert (sensor.xacc, sensor.yacc) == pytest.approx((0.0, 0.0), abs=0.3)
    assert sensor.zacc == pytest.approx(-9.81, abs=0.3)  # FRD: specific force points up = -z
    assert (sensor.xgyro, sensor.ygyro, sensor.zgyro) == pytest.approx((0, 0, 0), abs=0.01)
    n, e, d = DEFAULT_HOME_FIELD.ned_gauss()
    assert (sensor.xmag, sensor.ymag, sensor.zmag) == pytest.approx((n, e, d), abs=0.005)
    assert sensor.xmag != n  # noisy: PX4 flags a magnetometer that never changes as stale
    assert math.hypot(n, e, d) == pytest.approx(0.4824)
    alt = 488.0 + 0.05  # home AMSL + rest height
    isa_hpa = 1013.25 * (1.0 - 2.25577e-5 * alt) ** 5.25588
    assert sensor.abs_pressure == pytest.approx(isa_hpa, abs=0.05)  # 1 Pa noise = 0.01 hPa
    assert sensor.pressure_alt == pytest.approx(alt, abs=1e-3)
    assert st.advance()[0].fields_updated == 0x7 | 0x38  # no mag/baro between their frames


def test_magnetometer_turns_with_the_body() -> None:
    field = EarthField(0.0, 60.0, 0.5)
    n, _, d = field.ned_gauss()
    # World yaw +90 deg (z up, counter-clockwise): the nose points west, the right wing north.
    q = (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))
    mx, my, mz = mag_body_frd(q, field)
    assert (mx, my, mz) == pytest.approx((0.0, n, d), abs=1e-9)
    assert parse_field("3.41,63.16,0.4824") == DEFAULT_HOME_FIELD
    with pytest.raises(ValueError, match="--mag"):
        parse_field("3,63")


def test_hil_gps_units_and_position_around_home() -> None:
    home = GeoPoint(47.0, 8.0, 400.0)
    pos = GeoPoint(47.0 + math.degrees(1.0 / EARTH_RADIUS_M), 8.0, 400.5)
    msg = hil_gps(4000, pos, (0.3, -0.4, 0.1))
    assert msg.lat - round(home.lat_deg * 1e7) == round(math.degrees(1.0 / EARTH_RADIUS_M) * 1e7)
    assert msg.alt == 400_500  # mm
    assert (msg.vn, msg.ve, msg.vd, msg.vel) == (30, -40, 10, 50)  # cm/s
    assert msg.cog == round((math.degrees(math.atan2(-0.4, 0.3)) % 360) * 100)
    assert (msg.fix_type, msg.eph, msg.epv) == (3, 30, 40)
    assert hil_gps(0, pos, (0.0, 0.0, 0.0)).cog == 65535  # standing: course unknown


def test_distance_sensor_whole_cm_downward() -> None:
    msg = distance_sensor(12, 0.4349)
    assert (msg.current_distance, msg.min_distance, msg.max_distance) == (43, 2, 500)
    assert msg.orientation == mav.MAV_SENSOR_ROTATION_PITCH_270
    assert distance_sensor(0, 0.001).current_distance == 2  # held at the minimum


def test_actuator_controls_reach_the_mapped_rotor_and_disarmed_is_off() -> None:
    for motor, rotor in enumerate(ROTOR_OF_MOTOR):
        motors = [0.0] * 4
        motors[motor] = 1.0
        fractions = decode_controls(controls(motors)).fractions
        assert fractions[rotor] == 1.0 and sum(fractions) == 1.0
    off = decode_controls(controls([0.5] * 4, armed=False))
    assert off.fractions == (0.0,) * 4 and not off.armed and off.lockstep
    assert decode_controls(controls([math.nan, 0.5, 0.5, 0.5])).fractions[3] == 0.0
    assert thrust_fraction(0.5, 0.3) == pytest.approx(0.3 * 0.25 + 0.7 * 0.5)
    assert thrust_fraction(1.5) == 1.0 and thrust_fraction(-0.2) == 0.0


@pytest.mark.parametrize(
    ("raised", "axis", "sign"),
    [
        ((0, 1), "zgyro", +1.0),  # CCW motors 0, 1 (KM > 0) faster: yaw right
        ((0, 3), "xgyro", -1.0),  # right motors 0, 3 faster: roll left
        ((0, 2), "ygyro", +1.0),  # front motors 0, 2 faster: pitch up
    ],
)
def test_motor_differences_turn_the_body_as_px4_expects(
    raised: tuple[int, int], axis: str, sign: float
) -> None:
    st = stepper({"altimeter.fault.name": "none"})
    for _ in range(100):
        st.handle(controls([HOVER + 0.05] * 4))
        st.advance()
    assert st.physics.require().body.pz > 0.1
    motors = [HOVER + 0.05] * 4
    for m in raised:
        motors[m] += 0.05
    for _ in range(25):
        st.handle(controls(motors))
        sensor = st.advance()[0]
    assert sign * getattr(sensor, axis) > 0.05


def test_baro_carries_the_fault_and_the_range_stays_true() -> None:
    fault = {
        "altimeter.fault.name": "scheduled",
        "altimeter.fault.params": {"windows_s": [[0.2, 0.6]], "low_m": 0.15, "high_m": 0.15},
        "altimeter.noise_m": 0.0,
        "vehicle.baro_noise_pa": 0.0,
    }
    for target in ("baro", "rangefinder"):
        st = stepper(fault, target)
        rows = []
        for _ in range(200):
            for m in st.advance():
                if m.get_type() == "HIL_SENSOR" and m.fields_updated & 0x1A00:
                    rows.append(("baro", st.physics.require().t_s, m.pressure_alt - 488.05))
                if m.get_type() == "DISTANCE_SENSOR":
                    rows.append(
                        ("range", st.physics.require().t_s, m.current_distance / 100 - 0.05)
                    )
        for kind in ("baro", "range"):
            inside = [d for k, t, d in rows if k == kind and 0.25 < t < 0.55]
            outside = [d for k, t, d in rows if k == kind and t > 0.65]
            faulty = (kind == "baro") == (target == "baro")
            assert np.mean(inside) == pytest.approx(0.15 if faulty else 0.0, abs=0.006), (
                target,
                kind,
            )
            assert max(abs(d) for d in outside) < 0.006


def test_same_seed_same_sensor_bytes() -> None:
    packed = []
    for _ in range(2):
        st = stepper()
        enc = mav.MAVLink(None, 1, 200)
        out = b""
        for _ in range(GPS_EVERY * 2):
            st.handle(controls([0.45] * 4, time_usec=st.time_usec))
            out += b"".join(m.pack(enc) for m in st.advance())
        packed.append(out)
    assert packed[0] == packed[1]


@pytest.fixture
def served() -> Iterator[Px4SimServer]:
    s = settings({"altimeter.fault.name": "none"})
    server = build_server(s, 3, ("127.0.0.1", 0), None, home_of(s), speed=0.0)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    yield server
    server.stop()
    thread.join(timeout=5)
    server.close()


def test_lockstep_over_tcp_one_frame_per_controls_and_restart(served: Px4SimServer) -> None:
    px4 = Px4StandIn(served.address)
    try:
        times = [px4.frame()[0].time_usec for _ in range(5)]  # before any controls: paced
        assert np.diff(times).tolist() == [4000] * 4 and times[0] >= 4000
        seen = []
        for _ in range(50):
            seen += px4.step([HOVER + 0.1] * 4)
        # Lock-step: one new frame per controls message; none sent ahead while PX4 is silent
        # (the frames sent ahead before the first controls are caught up first).
        # The frames sent ahead before the first controls are answered late (stale: applied,
        # no step), so in the end every frame sent is one the stand-in read: 5 + 50.
        time.sleep(0.2)
        assert served.stepper.time_usec == px4.last_sensor_us
        assert served.stepper.stats.frames == 5 + 50
        assert served.stepper.stats.stale_controls < 50
        sensors = [m.time_usec for m in seen if m.get_type() == "HIL_SENSOR"]
        assert np.diff(sensors).tolist() == [4000] * 49
        assert served.stepper.physics.require().body.pz > 0.05  # thrust above hover lifted it
        kinds = {m.get_type() for m in seen}
        assert {"HIL_SENSOR", "DISTANCE_SENSOR", "HIL_GPS"} <= kinds
    finally:
        px4.close()
    deadline = time.monotonic() + 5.0
    while served.connected and time.monotonic() < deadline:
        time.sleep(0.01)  # until the server saw the close
    first_s = served.stepper.stats.frames * 0.004  # every frame it stepped, timeouts included
    assert served.now_s() == pytest.approx(first_s)  # the closed connection's time, once
    again = Px4StandIn(served.address)  # PX4 restarted: a fresh vehicle and clock
    try:
        assert again.frame()[0].time_usec == 4000
        # simulation time continues from the first connection's (paced frames go on meanwhile)
        assert first_s + 0.004 <= served.now_s() < first_s + 1.0
        assert served.stepper.physics.require().body.pz == pytest.approx(0.05)
        assert served.connections == 2 and served.stepper.stats.resets == 1
    finally:
        again.close()


def hold_on_baro(target: str, frames: int = 1500) -> list[tuple[float, float]]:
    """A stand-in altitude loop closed through the PX4 interface: equal motor controls from
    a PD on HIL_SENSOR's pressure altitude (the vehicle stays level); (t, true height) rows."""
    fault = {
        "altimeter.fault.name": "scheduled",
        "altimeter.fault.params": {"windows_s": [[3.0, 6.0]], "low_m": 0.15, "high_m": 0.15},
        "altimeter.noise_m": 0.0,
        "vehicle.baro_noise_pa": 0.0,
        "ground_effect.name": "none",
    }
    st = stepper(fault, target)
    ref, u, alt0, prev = 0.5, 0.0, None, None
    rows = []
    for _ in range(frames):
        st.handle(controls([u] * 4, time_usec=st.time_usec))
        for m in st.advance():
            if m.get_type() == "HIL_SENSOR" and m.fields_updated & 0x1A00:
                alt0 = m.pressure_alt if alt0 is None else alt0
                z = m.pressure_alt - alt0 + 0.05
                vz = 0.0 if prev is None else (z - prev) / (MAG_BARO_EVERY * 0.004)
                prev = z
                u = min(max(HOVER + 0.3 * (ref - z) - 0.15 * vz, 0.0), 1.0)
        rows.append((st.physics.require().t_s, st.physics.require().body.pz))
    return rows


def test_a_loop_closed_on_the_barometer_follows_the_baro_fault_only() -> None:
    """The thesis's failure through PX4's interface: a +0.15 m altimeter fault on the barometer
    moves a baro-holding vehicle 0.15 m down; on the rangefinder it does not touch it."""
    for target, drop in (("baro", 0.15), ("rangefinder", 0.0)):
        rows = hold_on_baro(target)
        before = np.mean([z for t, z in rows if 2.0 < t < 3.0])
        during = np.mean([z for t, z in rows if 5.0 < t < 6.0])
        assert before == pytest.approx(0.5, abs=0.02), target
        assert before - during == pytest.approx(drop, abs=0.02), target
