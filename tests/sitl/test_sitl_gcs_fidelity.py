"""What a real ground station (MAVProxy, QGroundControl) checks on connect, on the built-in
SITL as the firmware does it (docs/conformance.md, "What real GCSs see"): SYS_STATUS fence and
pre-arm bits, ARMING_CHECK, GPS_RAW_INT on ArduPilot, a MAVFTP NAK, PX4's take-off altitude."""

from __future__ import annotations

import math
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mav

from sitl.mavlink.ftp import HEADER
from tests.support.sitl_rig import LockstepRig

GEOFENCE, PREARM = mav.MAV_SYS_STATUS_GEOFENCE, mav.MAV_SYS_STATUS_PREARM_CHECK
NAN = math.nan


@pytest.fixture
def ardu() -> Any:
    r = LockstepRig("ardupilot")
    yield r
    r.close()


@pytest.fixture
def px4() -> Any:
    r = LockstepRig("px4")
    yield r
    r.close()


def _sys_status(rig: LockstepRig) -> Any:
    rig.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_SYS_STATUS)
    return rig.wait_for("SYS_STATUS")


def test_ardupilot_reports_the_fence_healthy_without_a_fence(ardu: LockstepRig) -> None:
    """GCS.cpp: GEOFENCE healthy unless the fence failed; not present when there is none."""
    s = _sys_status(ardu)
    assert s.onboard_control_sensors_health & GEOFENCE
    assert not s.onboard_control_sensors_present & GEOFENCE
    assert s.onboard_control_sensors_present & PREARM
    assert s.onboard_control_sensors_enabled & PREARM  # ARMING_CHECK 1
    assert s.onboard_control_sensors_health & PREARM  # STABILIZE, sensors healthy: can arm


def test_arming_check_is_a_parameter_that_switches_the_sensor_checks_off() -> None:
    rig = LockstepRig("ardupilot", {"autopilot.unhealthy_sensors": ["ABSOLUTE_PRESSURE"]})
    try:
        s = _sys_status(rig)
        assert not s.onboard_control_sensors_health & PREARM  # a pre-arm check fails
        rig.send(mav.MAVLink_param_request_read_message(1, 1, b"ARMING_CHECK", -1))
        assert rig.wait_for("PARAM_VALUE").param_value == 1.0
        assert rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mav.MAV_RESULT_DENIED
        rig.send(mav.MAVLink_param_set_message(1, 1, b"ARMING_CHECK", 0, mav.MAV_PARAM_TYPE_INT32))
        assert rig.wait_for("PARAM_VALUE").param_value == 0.0
        s = _sys_status(rig)
        assert not s.onboard_control_sensors_enabled & PREARM
        assert rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mav.MAV_RESULT_ACCEPTED
    finally:
        rig.close()


def test_px4_reports_prearm_health_only_and_no_fence(px4: LockstepRig) -> None:
    s = _sys_status(px4)
    assert s.onboard_control_sensors_health & PREARM
    assert not (s.onboard_control_sensors_present | s.onboard_control_sensors_enabled) & PREARM
    assert not s.onboard_control_sensors_health & GEOFENCE


def test_ardupilot_has_gps_raw_int_on_request_and_in_the_extended_status_group(
    ardu: LockstepRig,
) -> None:
    ack = ardu.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_GPS_RAW_INT)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    gps = ardu.wait_for("GPS_RAW_INT")
    ap = ardu.app.settings.autopilot
    assert gps.fix_type == mav.GPS_FIX_TYPE_3D_FIX and gps.satellites_visible == 15
    assert abs(gps.lat - ap.home_lat_deg * 1e7) < 20 and abs(gps.lon - ap.home_lon_deg * 1e7) < 20
    assert abs(gps.alt - ap.home_alt_amsl_m * 1000) < 200  # on the floor, mm
    ardu.send(
        mav.MAVLink_request_data_stream_message(1, 1, mav.MAV_DATA_STREAM_EXTENDED_STATUS, 4, 1)
    )
    got = [m for m in ardu.run(2.0) if m.get_type() == "GPS_RAW_INT"]
    assert 7 <= len(got) <= 9  # 4 Hz


def _ftp(rig: LockstepRig, opcode: int, data: bytes = b"", seq: int = 7) -> Any:
    body = (HEADER.pack(seq, 3, opcode, len(data), 0, 0, 0, 0) + data).ljust(251, b"\0")
    rig.send(mav.MAVLink_file_transfer_protocol_message(0, 1, 1, body))
    reply = rig.wait_for("FILE_TRANSFER_PROTOCOL")
    assert (reply.target_system, reply.target_component) == (255, 190)  # back to the asker
    return HEADER.unpack_from(bytes(reply.payload)), bytes(reply.payload)[HEADER.size :]


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_mavftp_says_no_such_file_at_once(personality: str) -> None:
    rig = LockstepRig(personality)
    try:
        (seq, session, opcode, size, req, _, _, _), data = _ftp(rig, 4, b"@PARAM/param.pck")
        assert (seq, session, opcode, size, req, data[0]) == (8, 3, 129, 1, 4, 10)  # NAK ENOENT
        (_, _, opcode, size, req, _, _, _), _ = _ftp(rig, 1)  # TerminateSession
        assert (opcode, size, req) == (128, 0, 1)  # ACK
        (_, _, opcode, _, _, _, _, _), data = _ftp(rig, 99)
        assert (opcode, data[0]) == (129, 7)  # UnknownCommand
    finally:
        rig.close()


def test_px4_takeoff_below_the_vehicle_is_raised_to_it_with_a_warning(px4: LockstepRig) -> None:
    """navigator/takeoff.cpp: a target AMSL under the current altitude is not flown down to:
    the command is accepted, the target raised, "Already higher than takeoff altitude"."""
    assert px4.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mav.MAV_RESULT_ACCEPTED
    ack = px4.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, 1.0)  # 1 m AMSL
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    warn = px4.wait_for("STATUSTEXT", lambda m: "Already higher" in m.text)
    assert warn.severity == mav.MAV_SEVERITY_CRITICAL
    px4.run(3.0)
    assert px4.app.vehicle.estimate.pos_m[2] < 0.1  # it stayed on the floor


def test_px4_takeoff_without_altitude_climbs_mis_takeoff_alt(px4: LockstepRig) -> None:
    px4.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    px4.send(mav.MAVLink_param_request_read_message(1, 1, b"MIS_TAKEOFF_ALT", -1))
    default_m = px4.wait_for("PARAM_VALUE").param_value
    home = px4.app.settings.autopilot.home_alt_amsl_m
    assert px4.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, NAN).result == 0
    px4.wait_for("STATUSTEXT", lambda m: "Using default takeoff altitude" in m.text)
    px4.wait_for("STATUSTEXT", lambda m: "Takeoff complete" in m.text, within_s=10.0)
    assert px4.app.vehicle.estimate.pos_m[2] == pytest.approx(default_m, abs=0.1)
    assert px4.command(mav.MAV_CMD_NAV_LAND).result == 0
    px4.wait_for("STATUSTEXT", lambda m: "Disarmed" in m.text, within_s=20.0)
    px4.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert px4.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, home + 0.5).result == 0
    px4.send(mav.MAVLink_param_request_read_message(1, 1, b"MIS_TAKEOFF_ALT", -1))
    assert px4.wait_for("PARAM_VALUE").param_value == default_m  # param7 leaves it alone
