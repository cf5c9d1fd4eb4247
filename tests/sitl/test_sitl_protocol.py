"""The SITL's MAVLink behaviour, through real UDP sockets against a lock-step vehicle:
identification, commands and their ACKs, message intervals, parameters, telemetry contents
and frames, setpoints, and robustness against bad input."""

from __future__ import annotations

import itertools
import math
import struct
from typing import Any

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from core.mavlink.encodings import Px4AutoSub, Px4Main
from sitl.mavlink import px4
from tests.support.sitl_rig import LockstepRig, Peer, start_offboard, take_off

NAN = math.nan


def last(rig: LockstepRig, mtype: str) -> Any:
    return next(m for _, m in reversed(rig.log) if m.get_type() == mtype)


@pytest.fixture
def ardu() -> Any:
    r = LockstepRig("ardupilot")
    yield r
    r.close()


# -- identification ---------------------------------------------------------------------------


def test_px4_heartbeat(rig: LockstepRig) -> None:
    hb = next(m for m in rig.run(1.1) if m.get_type() == "HEARTBEAT")
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert (hb.type, hb.autopilot) == (mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4)
    assert hb.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert px4.decode_custom_mode(hb.custom_mode) == px4.HOLD
    assert hb.system_status == mav.MAV_STATE_STANDBY


def test_ardupilot_heartbeat(ardu: LockstepRig) -> None:
    hb = next(m for m in ardu.run(1.1) if m.get_type() == "HEARTBEAT")
    assert hb.autopilot == mav.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.custom_mode == 0  # STABILIZE


def test_configured_ids_are_used() -> None:
    r = LockstepRig(overrides={"autopilot.system_id": 42, "autopilot.component_id": 7})
    try:
        hb = next(m for m in r.run(1.1) if m.get_type() == "HEARTBEAT")
        assert (hb.get_srcSystem(), hb.get_srcComponent()) == (42, 7)
        ack = r.command(mav.MAV_CMD_REQUEST_MESSAGE, 148, target=42, component=7)
        assert ack.result == mav.MAV_RESULT_ACCEPTED
    finally:
        r.close()


# -- commands ---------------------------------------------------------------------------------


def test_unknown_commands_get_unsupported(rig: LockstepRig) -> None:
    ack = rig.command(mav.MAV_CMD_DO_FLIGHTTERMINATION, 1)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED
    assert (ack.target_system, ack.target_component) == (255, 190)
    rig.send(
        mav.MAVLink_command_int_message(
            1, 1, 0, mav.MAV_CMD_DO_REPOSITION, 0, 0, 0, 0, 0, 0, 0, 0, 0
        )
    )
    ack = rig.wait_for("COMMAND_ACK", lambda m: m.command == mav.MAV_CMD_DO_REPOSITION)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED


def test_command_int_is_handled_like_command_long(rig: LockstepRig) -> None:
    rig.send(
        mav.MAVLink_command_int_message(
            1, 1, 0, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 1, 0, 0, 0, 0, 0, 0
        )
    )
    ack = rig.wait_for("COMMAND_ACK", lambda m: m.command == mav.MAV_CMD_COMPONENT_ARM_DISARM)
    assert ack.result == mav.MAV_RESULT_ACCEPTED and rig.app.vehicle.armed


def test_arm_takeoff_hold_land_disarm(rig: LockstepRig) -> None:
    take_off(rig)
    rig.run(1.1)
    hb = last(rig, "HEARTBEAT")
    assert px4.decode_custom_mode(hb.custom_mode) == px4.HOLD  # PX4 holds after take-off
    assert hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    rig.run(3.0)
    assert rig.app.vehicle.estimate.pos_m[2] == pytest.approx(1.0, abs=0.05)
    assert rig.command(mav.MAV_CMD_NAV_LAND).result == mav.MAV_RESULT_ACCEPTED
    t_land = rig.now
    rig.wait_for("STATUSTEXT", lambda m: "Disarmed" in m.text, within_s=8.0)
    # ~0.95 m at MPC_LAND_SPEED 0.4 m/s, then COM_DISARM_LAND 2 s
    assert 2.0 + 2.0 < rig.now - t_land < 2.0 + 4.0
    assert not rig.app.vehicle.armed and rig.app.vehicle.on_ground


def test_disarm_in_air_is_denied_unless_forced_and_arming_in_air_is_denied(
    rig: LockstepRig,
) -> None:
    take_off(rig)
    ack = rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    assert ack.result == mav.MAV_RESULT_DENIED
    assert "Disarming denied: not landed" in rig.wait_for("STATUSTEXT").text
    assert rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196).result == 0  # forced
    assert not rig.app.vehicle.armed
    ack = rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)  # falling, not yet on the floor
    assert not rig.app.vehicle.on_ground
    assert ack.result == mav.MAV_RESULT_DENIED
    assert any("Arming denied: vehicle is in the air" in t for t in rig.texts())


def test_takeoff_needs_arming(rig: LockstepRig) -> None:
    ack = rig.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, NAN)
    assert ack.result == mav.MAV_RESULT_DENIED
    assert "Takeoff denied: disarmed" in rig.wait_for("STATUSTEXT").text


def test_takeoff_altitude_from_param7_amsl(rig: LockstepRig) -> None:
    rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    home = rig.app.settings.autopilot.home_alt_amsl_m
    assert rig.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, home + 1.5).result == 0
    rig.wait_for("STATUSTEXT", lambda m: "Takeoff complete" in m.text, within_s=8.0)
    rig.run(4.0)
    assert rig.app.vehicle.estimate.pos_m[2] == pytest.approx(1.5, abs=0.05)


def test_unavailable_modes_are_denied_with_reason(rig: LockstepRig) -> None:
    ack = rig.command(mav.MAV_CMD_DO_SET_MODE, 1, Px4Main.AUTO, Px4AutoSub.MISSION)
    assert ack.result == mav.MAV_RESULT_DENIED
    assert "MISSION not available" in rig.wait_for("STATUSTEXT").text
    ack = rig.command(mav.MAV_CMD_DO_SET_MODE, 0, Px4Main.POSCTL, 0)
    assert ack.result == mav.MAV_RESULT_DENIED  # no custom-mode flag


def test_offboard_needs_a_recent_setpoint(rig: LockstepRig) -> None:
    """PX4's offboardCheck.cpp: OFFBOARD once one setpoint is younger than COM_OF_LOSS_T."""
    take_off(rig)
    ack = rig.command(mav.MAV_CMD_DO_SET_MODE, 1, Px4Main.OFFBOARD, 0)
    assert ack.result == mav.MAV_RESULT_DENIED
    assert "Offboard denied" in rig.wait_for("STATUSTEXT").text
    rig.velocity(0, 0, 0)  # one setpoint, then older than COM_OF_LOSS_T (1 s)
    rig.run(1.5)
    ack = rig.command(mav.MAV_CMD_DO_SET_MODE, 1, Px4Main.OFFBOARD, 0)
    assert ack.result == mav.MAV_RESULT_DENIED
    rig.velocity(0, 0, 0)  # one fresh setpoint is enough
    ack = rig.command(mav.MAV_CMD_DO_SET_MODE, 1, Px4Main.OFFBOARD, 0)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    hb = rig.wait_for("HEARTBEAT", within_s=1.1)
    assert px4.decode_custom_mode(hb.custom_mode) == px4.OFFBOARD


def test_offboard_started_after_a_short_stream(rig: LockstepRig) -> None:
    take_off(rig)
    ack = start_offboard(rig, (0.0, 0.0, 0.0))
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    hb = rig.wait_for("HEARTBEAT", within_s=1.1)
    assert px4.decode_custom_mode(hb.custom_mode) == px4.OFFBOARD


def test_request_message_one_shots(rig: LockstepRig) -> None:
    assert rig.command(mav.MAV_CMD_REQUEST_MESSAGE, 148).result == mav.MAV_RESULT_ACCEPTED
    version = rig.wait_for("AUTOPILOT_VERSION")
    for cap in (
        mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2,
        mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED,
        mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT,
        mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE,
    ):
        assert version.capabilities & cap
    rig.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_HOME_POSITION)
    home = rig.wait_for("HOME_POSITION")
    ap = rig.app.settings.autopilot
    assert home.latitude == round(ap.home_lat_deg * 1e7)
    assert home.altitude == round(ap.home_alt_amsl_m * 1000)
    ack = rig.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_BATTERY_STATUS)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED


def test_set_message_interval(rig: LockstepRig) -> None:
    def intervals_ms(mtype: str, sim_s: float) -> set[int]:
        stamps = [m.time_boot_ms for m in rig.run(sim_s) if m.get_type() == mtype]
        return {b - a for a, b in itertools.pairwise(stamps)}

    rig.run(0.1)
    assert intervals_ms("ATTITUDE", 1.0) == {20}  # 50 Hz default (autopilot.stream_rates_hz)
    att = mav.MAVLINK_MSG_ID_ATTITUDE
    assert rig.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, att, 100_000).result == 0
    assert intervals_ms("ATTITUDE", 1.0) == {100}
    assert rig.command(mav.MAV_CMD_GET_MESSAGE_INTERVAL, att).result == 0
    assert rig.wait_for("MESSAGE_INTERVAL").interval_us == 100_000
    rig.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, att, -1)
    assert not any(m.get_type() == "ATTITUDE" for m in rig.run(1.0))
    rig.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, att, 0)
    assert intervals_ms("ATTITUDE", 1.0) == {20}
    ack = rig.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_BATTERY_STATUS, 1e5)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED


def test_timestamps_are_simulation_time(rig: LockstepRig) -> None:
    rig.run(2.0)
    att = last(rig, "ATTITUDE")
    assert abs(att.time_boot_ms / 1000.0 - rig.now) <= 0.05  # one drain period
    alt = last(rig, "ALTITUDE")
    t_alt = alt.time_usec * 1e-6
    period = rig.app.settings.altimeter.period_s
    assert t_alt == pytest.approx(round(t_alt / period) * period, abs=1e-6)  # published samples
    rig.send(mav.MAVLink_timesync_message(0, 123456))
    ts = rig.wait_for("TIMESYNC")
    assert ts.ts1 == 123456 and abs(ts.tc1 * 1e-9 - rig.now) < 0.05


# -- parameters -------------------------------------------------------------------------------


def test_parameter_protocol(rig: LockstepRig) -> None:
    rig.send(mav.MAVLink_param_request_list_message(1, 1))
    values = [m for m in rig.run(0.1) if m.get_type() == "PARAM_VALUE"]
    assert values and len(values) == values[0].param_count
    names = {m.param_id for m in values}
    for name in ("COM_OF_LOSS_T", "COM_OBL_RC_ACT", "MPC_XY_VEL_MAX", "SIM_GE_MODEL"):
        assert name in names
    rig.send(mav.MAVLink_param_set_message(1, 1, b"COM_OF_LOSS_T", 0.5, mav.MAV_PARAM_TYPE_REAL32))
    value = rig.wait_for("PARAM_VALUE")
    assert (value.param_id, value.param_value) == ("COM_OF_LOSS_T", 0.5)
    assert rig.app.settings.autopilot.failsafe.com_of_loss_t_s == 0.5
    rig.send(mav.MAVLink_param_set_message(1, 1, b"COM_OF_LOSS_T", 99.0, 9))
    assert rig.wait_for("PARAM_VALUE").param_value == 0.5  # refused: value unchanged
    assert "outside" in rig.wait_for("STATUSTEXT").text
    five = struct.unpack("<f", struct.pack("<i", 5))[0]  # PX4 sends integers byte-wise
    rig.send(mav.MAVLink_param_set_message(1, 1, b"COM_OBL_RC_ACT", five, 6))
    value = rig.wait_for("PARAM_VALUE")
    assert struct.unpack("<i", struct.pack("<f", value.param_value))[0] == 5
    rig.send(mav.MAVLink_param_request_read_message(1, 1, b"MPC_XY_VEL_MAX", -1))
    assert rig.wait_for("PARAM_VALUE").param_value == rig.app.settings.inner_loop.max_vxy_m_s


def test_simulator_model_parameter_rebuilds_the_vehicle_only_when_disarmed(
    rig: LockstepRig,
) -> None:
    rig.send(mav.MAVLink_param_request_read_message(1, 1, b"SIM_GE_MODEL", -1))
    current = struct.unpack("<i", struct.pack("<f", rig.wait_for("PARAM_VALUE").param_value))[0]
    other = 0 if current != 0 else 1
    raw = struct.unpack("<f", struct.pack("<i", other))[0]
    rig.send(mav.MAVLink_param_set_message(1, 1, b"SIM_GE_MODEL", raw, 6))
    assert "Vehicle rebuilt" in rig.wait_for("STATUSTEXT").text
    from plugins.ground_effect import GROUND_EFFECTS

    assert rig.app.settings.ground_effect.name == GROUND_EFFECTS.names()[other]
    t_before = rig.now
    rig.run(0.5)
    assert rig.now > t_before  # time continues across the rebuild
    rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    back = struct.unpack("<f", struct.pack("<i", current))[0]
    rig.send(mav.MAVLink_param_set_message(1, 1, b"SIM_GE_MODEL", back, 6))
    assert "while disarmed" in rig.wait_for("STATUSTEXT").text
    assert rig.app.settings.ground_effect.name == GROUND_EFFECTS.names()[other]


# -- telemetry --------------------------------------------------------------------------------


def test_telemetry_contents_and_frames(rig: LockstepRig) -> None:
    rig.run(1.1)
    assert last(rig, "EXTENDED_SYS_STATE").landed_state == mav.MAV_LANDED_STATE_ON_GROUND
    imu = last(rig, "HIGHRES_IMU")
    assert imu.zacc == pytest.approx(-9.81, abs=0.2)  # FRD specific force at rest
    take_off(rig)
    rig.run(3.0)
    v = rig.app.vehicle
    assert last(rig, "EXTENDED_SYS_STATE").landed_state == mav.MAV_LANDED_STATE_IN_AIR
    lpos = last(rig, "LOCAL_POSITION_NED")
    assert lpos.z == pytest.approx(-v.estimate.pos_m[2], abs=0.03)  # NED down = -altitude
    sim = last(rig, "SIM_STATE")
    home = rig.app.settings.autopilot.home_alt_amsl_m
    assert sim.alt - home == pytest.approx(v.truth.pos_m[2], abs=0.03)
    assert math.hypot(sim.q1, sim.q2, sim.q3, sim.q4) == pytest.approx(1.0, abs=1e-5)
    dist = last(rig, "DISTANCE_SENSOR")
    assert dist.orientation == mav.MAV_SENSOR_ROTATION_PITCH_270
    assert dist.current_distance == pytest.approx(v.range_m * 100.0, abs=3.0)
    alt = last(rig, "ALTITUDE")
    assert alt.altitude_local == pytest.approx(v.altimeter.published[1], abs=0.05)
    assert alt.altitude_amsl == pytest.approx(home + alt.altitude_local, abs=1e-3)
    press = last(rig, "SCALED_PRESSURE")
    assert 900.0 < press.press_abs < 1100.0


def test_velocity_setpoints_drive_the_vehicle_in_local_and_body_frames(rig: LockstepRig) -> None:
    take_off(rig)
    assert start_offboard(rig, (0.4, -0.3, 0.0)).result == 0
    for _ in range(30):
        rig.velocity(0.4, -0.3, 0.0)
        rig.run(0.1)
    sim = last(rig, "SIM_STATE")
    assert (sim.vn, sim.ve, sim.vd) == pytest.approx((0.4, -0.3, 0.0), abs=0.05)
    # Body frame, yawing to +90 deg (east) with the yaw field: forward becomes east.
    for _ in range(40):
        rig.velocity(0.0, 0.0, 0.0, mask=2503)  # yaw used
        rig.send(
            mav.MAVLink_set_position_target_local_ned_message(
                0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 2503, 0, 0, 0, 0, 0, 0, 0, 0, 0, math.pi / 2, 0
            )
        )
        rig.run(0.1)
    assert last(rig, "ATTITUDE").yaw == pytest.approx(math.pi / 2, abs=0.05)
    for _ in range(30):
        rig.velocity(0.3, 0.0, -0.2, frame=mav.MAV_FRAME_BODY_NED)
        rig.run(0.1)
    sim = last(rig, "SIM_STATE")
    assert (sim.vn, sim.ve, sim.vd) == pytest.approx((0.0, 0.3, -0.2), abs=0.05)


def test_position_setpoints_are_ignored_with_a_reason(rig: LockstepRig) -> None:
    take_off(rig)
    start_offboard(rig, (0.0, 0.0, 0.0))
    x0 = rig.app.vehicle.truth.pos_m.copy()
    for _ in range(20):
        rig.velocity(0.0, 0.0, 0.0)
        rig.send(
            mav.MAVLink_set_position_target_local_ned_message(
                0, 1, 1, 1, 0b110111111000, 5.0, 5.0, -2.0, 0, 0, 0, 0, 0, 0, 0, 0
            )
        )
        rig.run(0.1)
    assert np.linalg.norm(rig.app.vehicle.truth.pos_m - x0) < 0.1
    assert any("Position setpoints not supported" in t for t in rig.texts())
    assert rig.app.endpoint.counters.rejected_setpoints == 20
    rig.run(1.1)
    assert last(rig, "SYS_STATUS").errors_count3 == 20


# -- robustness -------------------------------------------------------------------------------


def test_bad_input_is_ignored_and_counted_while_the_vehicle_flies(rig: LockstepRig) -> None:
    take_off(rig)
    assert start_offboard(rig, (0.4, 0.0, 0.0)).result == 0
    rng = np.random.default_rng(7)
    intruder = Peer(sysid=2, compid=1)
    frame = bytearray(rig.gcs.frame(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)))
    frame[-1] ^= 0xFF  # wrong CRC
    unknown = bytes([0xFD, 1, 0, 0, 0, 255, 190, 0xDE, 0xBC, 0x0A, 0x55, 0x12, 0x34])
    n = 20
    for _ in range(n):
        rig.velocity(0.4, 0.0, 0.0)
        rig.gcs.send_raw(
            rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8).tobytes(), rig.addr
        )
        rig.gcs.send_raw(bytes(frame), rig.addr)
        rig.gcs.send_raw(unknown, rig.addr)
        intruder.send(  # a setpoint for system 2 must not move us
            mav.MAVLink_set_position_target_local_ned_message(
                0, 2, 1, 1, 3527, 0, 0, 0, -3.0, 0, -1.0, 0, 0, 0, 0, 0
            ),
            rig.addr,
        )
        rig.run(0.1)
    rig.run(1.0)
    c = rig.app.endpoint.counters
    assert c.bad_frames >= 2 * n  # at least the wrong-CRC frames and the garbage datagrams
    assert c.unknown_messages == n
    assert c.foreign_target == n
    status = last(rig, "SYS_STATUS")
    assert status.errors_comm == min(c.bad_frames, 65535)
    assert (status.errors_count1, status.errors_count2) == (n, n)
    sim = last(rig, "SIM_STATE")
    assert rig.app.vehicle.armed and not rig.app.vehicle.on_ground
    assert sim.vn == pytest.approx(0.4, abs=0.05) and abs(sim.vd) < 0.05
    intruder.close()


def test_lockstep_runs_are_bit_identical() -> None:
    def flight() -> list[bytes]:
        r = LockstepRig()
        try:
            take_off(r)
            start_offboard(r, (0.2, 0.1, -0.1))
            r.run(2.0)
            return [bytes(m.get_payload()) for _, m in r.log if m.get_type() == "SIM_STATE"]
        finally:
            r.close()

    a, b = flight(), flight()
    assert len(a) > 100 and a == b


# -- ArduPilot rules ---------------------------------------------------------------------------


def test_ardupilot_mode_and_arming_rules(ardu: LockstepRig) -> None:
    ack = ardu.command(mav.MAV_CMD_DO_SET_MODE, 1, 9)  # LAND
    assert ack.result == 0
    ack = ardu.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == mav.MAV_RESULT_DENIED
    assert "Mode not armable" in ardu.wait_for("STATUSTEXT").text
    ardu.send(mav.MAVLink_set_mode_message(1, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0))
    ack = ardu.wait_for("COMMAND_ACK", lambda m: m.command == mav.MAVLINK_MSG_ID_SET_MODE)
    assert ack.result == 0 and ardu.wait_for("HEARTBEAT", within_s=1.1).custom_mode == 0
    assert ardu.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
    ack = ardu.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 1.0)
    assert ack.result == mav.MAV_RESULT_FAILED  # not in GUIDED (FAILED, as ArduCopter answers)
    assert "not in GUIDED" in ardu.wait_for("STATUSTEXT").text
    ardu.velocity(0.5, 0, 0)
    ardu.run(0.1)
    assert ardu.app.endpoint.counters.rejected_setpoints == 1
    ack = ardu.command(mav.MAV_CMD_DO_SET_MODE, 1, 6)  # RTL: not simulated
    assert ack.result == mav.MAV_RESULT_DENIED


def test_preflight_auto_disarm(rig: LockstepRig) -> None:
    rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    rig.run(rig.app.settings.autopilot.failsafe.disarm_preflight_s - 0.5)
    assert rig.app.vehicle.armed
    rig.run(1.0)
    assert not rig.app.vehicle.armed
    assert any("no takeoff within 10 s" in t for t in rig.texts())


# -- camera hook --------------------------------------------------------------------------------


def test_camera_frames_travel_on_the_links() -> None:
    r = LockstepRig(overrides={"camera.enabled": True})
    try:
        msgs = r.run(0.99)  # frames are due at k / rate_hz: 0, 1/15, ..., 14/15 s
        rate = r.app.settings.camera.rate_hz
        copies = r.app.settings.camera.header_copies
        triggers = [m for m in msgs if m.get_type() == "CAMERA_TRIGGER"][::copies]
        assert [m.seq for m in triggers] == list(range(round(rate)))
        tick_us = 1e6 / r.app.settings.inner_loop.rate_hz  # frames are taken at control periods
        for k, m in enumerate(triggers):
            assert k * 1e6 / rate <= m.time_usec <= k * 1e6 / rate + tick_us
        # each frame: `copies` x (trigger, handshake), then exactly `packets` chunks numbered
        # 0..packets-1, then the parity chunks (seqnr >= 0x8000)
        frames: list[tuple[list[str], int, list[int]]] = []
        for m in msgs:
            kind = m.get_type()
            if kind == "CAMERA_TRIGGER" and (not frames or frames[-1][2]):
                frames.append(([], 0, []))
            if kind in ("CAMERA_TRIGGER", "DATA_TRANSMISSION_HANDSHAKE") and frames:
                frames[-1][0].append(kind)
                if kind == "DATA_TRANSMISSION_HANDSHAKE":
                    frames[-1] = (frames[-1][0], m.packets, frames[-1][2])
            elif kind == "ENCAPSULATED_DATA" and frames:
                frames[-1][2].append(m.seqnr)
        assert len(frames) == len(triggers)
        header = ["CAMERA_TRIGGER", "DATA_TRANSMISSION_HANDSHAKE"] * copies
        for kinds, n, seqnrs in frames:
            assert kinds == header and seqnrs[:n] == list(range(n))
            assert all(s >= 0x8000 for s in seqnrs[n:]) and len(seqnrs) > n
    finally:
        r.close()
