"""Telemetry messages built from the simulated vehicle, converted to MAVLink frames here.

What the autopilot believes (LOCAL_POSITION_NED, ALTITUDE with the faulty altimeter, ATTITUDE)
and what it measures (HIGHRES_IMU, SCALED_PRESSURE, DISTANCE_SENSOR) are kept apart from the
ground truth, which only SIM_STATE carries. Timestamps are simulation time since boot.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as apm
from pymavlink.dialects.v20 import common as mav

from core.mavlink.encodings import sensor_bits
from core.mavlink.frames import (
    GeoPoint,
    flu_to_frd,
    quat_to_ned,
    world_to_geodetic,
    world_to_ned,
)
from sitl.mavlink.endpoint import Counters
from sitl.mavlink.personality import Personality
from sitl.mavlink.streams import STREAMABLE
from sitl.state import quat_to_euler

SENSORS = (
    mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mav.MAV_SYS_STATUS_SENSOR_OPTICAL_FLOW
    | mav.MAV_SYS_STATUS_SENSOR_LASER_POSITION
    | mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mav.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
)
HIGHRES_FIELDS = 0x3F | (1 << 9) | (1 << 11) | (1 << 12)
"""HIGHRES_IMU.fields_updated: accel, gyro, abs pressure, pressure altitude, temperature."""
RANGE_MIN_CM, RANGE_MAX_CM = 10, 500
SEA_LEVEL_PA = 101_325.0
FLIGHT_SW_VERSION = {"px4": (1, 15, 0), "ardupilot": (4, 5, 0)}
UINT16_MAX = 65535
GPS_SATELLITES = 15  # ArduPilot's simulator GPS driver (libraries/AP_GPS/AP_GPS_SITL.cpp)
GPS_DOP_CENTI = 100  # HDOP/VDOP x 100, the same driver's
EKF_STATUS_REPORT_ID = apm.MAVLINK_MSG_ID_EKF_STATUS_REPORT


def _u16(n: int) -> int:
    return min(int(n), UINT16_MAX)


def pressure_altitude_m(pressure_pa: float) -> float:
    """ISA pressure altitude [m] (troposphere)."""
    return 44_330.0 * (1.0 - (pressure_pa / SEA_LEVEL_PA) ** 0.190295)


def _sw_version(personality: str) -> int:
    major, minor, patch = FLIGHT_SW_VERSION[personality]
    return (major << 24) | (minor << 16) | (patch << 8) | 0xFF  # 0xFF = official release


class Telemetry:
    """Builds each streamable message (by id) for simulation time ``now_s``."""

    def __init__(
        self,
        personality: Personality,
        home: GeoPoint,
        counters: Counters,
        sysid: int,
        gravity_m_s2: float,
        load: Callable[[], float],
    ) -> None:
        self.personality = personality
        self.gravity_m_s2 = gravity_m_s2
        self.t_offset_s = 0.0
        """Simulation time at which the current vehicle was built (its clock starts at 0)."""
        self.home = home
        self.counters = counters
        self.sysid = sysid
        self._load = load
        self._prev_vel: tuple[float, np.ndarray] | None = None
        self._builders: dict[int, Callable[[float], Any]] = {
            mav.MAVLINK_MSG_ID_HEARTBEAT: self.heartbeat,
            mav.MAVLINK_MSG_ID_SYS_STATUS: self.sys_status,
            mav.MAVLINK_MSG_ID_ATTITUDE: self.attitude,
            mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: self.attitude_quaternion,
            mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self.local_position_ned,
            mav.MAVLINK_MSG_ID_ALTITUDE: self.altitude,
            mav.MAVLINK_MSG_ID_DISTANCE_SENSOR: self.distance_sensor,
            mav.MAVLINK_MSG_ID_SCALED_PRESSURE: self.scaled_pressure,
            mav.MAVLINK_MSG_ID_HIGHRES_IMU: self.highres_imu,
            mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self.extended_sys_state,
            mav.MAVLINK_MSG_ID_HOME_POSITION: self.home_position,
            mav.MAVLINK_MSG_ID_SIM_STATE: self.sim_state,
            mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: self.altimeter_fault_truth,
            mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self.autopilot_version,
            mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self.global_position_int,
            EKF_STATUS_REPORT_ID: self.ekf_status_report,
            mav.MAVLINK_MSG_ID_GPS_RAW_INT: self.gps_raw_int,
        }
        # a view with only ``.vehicle`` (the JSON physics' companion link) publishes everything
        unpublished: frozenset[str] = getattr(personality, "unpublished", frozenset())
        self._unpublished = {STREAMABLE[name] for name in unpublished}

    @property
    def vehicle(self) -> Any:
        return self.personality.vehicle

    def can_build(self, msg_id: int) -> bool:
        return msg_id in self._builders and msg_id not in self._unpublished

    def build(self, msg_id: int, now_s: float) -> Any | None:
        """The message ``msg_id`` now, or None when there is nothing to report yet."""
        return self._builders[msg_id](now_s)

    # -- messages ---------------------------------------------------------------------------------

    def heartbeat(self, now_s: float) -> Any:
        base, custom = self.personality.heartbeat_modes()
        return mav.MAVLink_heartbeat_message(
            mav.MAV_TYPE_QUADROTOR,
            self.personality.autopilot_type,
            base,
            custom,
            self.personality.system_status,
            3,
        )

    def sys_status(self, now_s: float) -> Any:
        """Sensors present / enabled / healthy, plus the personality's own status bits (e.g.
        ArduPilot's GEOFENCE health and PREARM_CHECK), load and the endpoint's counters."""
        c = self.counters
        unhealthy = sensor_bits(self.personality.settings.autopilot.unhealthy_sensors, SENSORS)
        enabled = SENSORS
        if not self.vehicle.armed:
            enabled &= ~mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        extra = self.personality.sys_status_bits()
        return mav.MAVLink_sys_status_message(
            SENSORS | extra.present,
            enabled | extra.enabled,
            (SENSORS & ~unhealthy) | extra.healthy,
            _u16(round(1000.0 * self._load())),
            UINT16_MAX,  # battery not simulated: voltage unknown
            -1,
            -1,
            0,
            _u16(c.bad_frames),
            _u16(c.unknown_messages),
            _u16(c.foreign_target),
            _u16(c.rejected_setpoints),
            _u16(c.unhandled),
        )

    def attitude(self, now_s: float) -> Any:
        est, gyro = self.vehicle.estimate, self.vehicle.imu.gyro_body_rad_s
        roll, pitch, yaw = quat_to_euler(quat_to_ned(est.q_body_to_world))
        p, q, r = flu_to_frd(gyro)
        return mav.MAVLink_attitude_message(_ms(now_s), roll, pitch, yaw, p, q, r)

    def attitude_quaternion(self, now_s: float) -> Any:
        est, gyro = self.vehicle.estimate, self.vehicle.imu.gyro_body_rad_s
        w, x, y, z = quat_to_ned(est.q_body_to_world)
        p, q, r = flu_to_frd(gyro)
        return mav.MAVLink_attitude_quaternion_message(_ms(now_s), w, x, y, z, p, q, r)

    def local_position_ned(self, now_s: float) -> Any:
        est = self.vehicle.estimate
        x, y, z = world_to_ned(est.pos_m)
        vx, vy, vz = world_to_ned(est.vel_m_s)
        return mav.MAVLink_local_position_ned_message(_ms(now_s), x, y, z, vx, vy, vz)

    def global_position_int(self, now_s: float) -> Any:
        """The estimate as GLOBAL_POSITION_INT: lat/lon [degE7], AMSL and relative altitude
        [mm], NED velocity [cm/s], heading [cdeg]."""
        est = self.vehicle.estimate
        geo = world_to_geodetic(est.pos_m, self.home)
        vn, ve, vd = world_to_ned(est.vel_m_s)
        yaw = quat_to_euler(quat_to_ned(est.q_body_to_world))[2]
        return mav.MAVLink_global_position_int_message(
            _ms(now_s),
            round(geo.lat_deg * 1e7),
            round(geo.lon_deg * 1e7),
            round(geo.alt_amsl_m * 1000.0),
            round(float(est.pos_m[2]) * 1000.0),
            round(vn * 100.0),
            round(ve * 100.0),
            round(vd * 100.0),
            round(math.degrees(yaw) % 360.0 * 100.0),
        )

    def gps_raw_int(self, now_s: float) -> Any:
        """The simulated GPS as ArduPilot's ``AP_GPS::send_mavlink_gps_raw`` reports it: a 3D
        fix at the true position with 15 satellites and HDOP/VDOP 1.0 as ArduPilot's simulator
        GPS driver (``libraries/AP_GPS/AP_GPS_SITL.cpp``), ground speed [cm/s], course [cdeg]."""
        truth = self.vehicle.truth
        geo = world_to_geodetic(truth.pos_m, self.home)
        vn, ve, _ = world_to_ned(truth.vel_m_s)
        course = math.degrees(math.atan2(ve, vn)) % 360.0
        return mav.MAVLink_gps_raw_int_message(
            round(now_s * 1e6),
            mav.GPS_FIX_TYPE_3D_FIX,
            round(geo.lat_deg * 1e7),
            round(geo.lon_deg * 1e7),
            round(geo.alt_amsl_m * 1000.0),
            GPS_DOP_CENTI,
            GPS_DOP_CENTI,
            round(math.hypot(vn, ve) * 100.0),
            round(course * 100.0),
            GPS_SATELLITES,
        )

    def ekf_status_report(self, now_s: float) -> Any:
        """ArduPilot's EKF_STATUS_REPORT: attitude, velocities and relative/absolute positions
        valid (the simulated estimator has no failure modes), small innovation ratios."""
        flags = 0x01 | 0x02 | 0x04 | 0x08 | 0x10 | 0x20 | 0x40 | 0x100 | 0x200
        return apm.MAVLink_ekf_status_report_message(flags, 0.1, 0.1, 0.1, 0.1, 0.0, 0.0)

    def altitude(self, now_s: float) -> Any | None:
        """The altimeter's latest published reading (every ``altimeter.period_s``), stamped with
        the time it was taken; bottom clearance from the range sensor."""
        published = self.vehicle.altimeter.published
        if published is None:
            return None
        t_s, alt_m = published
        amsl = self.home.alt_amsl_m + alt_m
        rng = float(self.vehicle.range_m)
        return mav.MAVLink_altitude_message(
            _us(self.t_offset_s + t_s), amsl, amsl, alt_m, alt_m, rng, rng
        )

    def distance_sensor(self, now_s: float) -> Any:
        """Whole cm, truncated as ArduPilot's ``GCS_MAVLINK::send_distance_sensor`` and PX4's
        DISTANCE_SENSOR stream convert their float metres to uint16."""
        cm = max(0, min(int(float(self.vehicle.range_m) * 100.0), UINT16_MAX))
        return mav.MAVLink_distance_sensor_message(
            _ms(now_s),
            RANGE_MIN_CM,
            RANGE_MAX_CM,
            cm,
            mav.MAV_DISTANCE_SENSOR_ULTRASOUND,
            0,
            mav.MAV_SENSOR_ROTATION_PITCH_270,
            255,
        )

    def scaled_pressure(self, now_s: float) -> Any:
        imu = self.vehicle.imu
        return mav.MAVLink_scaled_pressure_message(
            _ms(now_s), imu.pressure_pa / 100.0, 0.0, round(imu.temperature_c * 100.0)
        )

    def highres_imu(self, now_s: float) -> Any:
        imu = self.vehicle.imu
        ax, ay, az = flu_to_frd(imu.accel_body_m_s2)
        gx, gy, gz = flu_to_frd(imu.gyro_body_rad_s)
        return mav.MAVLink_highres_imu_message(
            _us(now_s),
            ax,
            ay,
            az,
            gx,
            gy,
            gz,
            0.0,
            0.0,
            0.0,
            imu.pressure_pa / 100.0,
            0.0,
            pressure_altitude_m(imu.pressure_pa),
            imu.temperature_c,
            HIGHRES_FIELDS,
        )

    def extended_sys_state(self, now_s: float) -> Any:
        return mav.MAVLink_extended_sys_state_message(
            mav.MAV_VTOL_STATE_UNDEFINED, self.personality.landed_state
        )

    def home_position(self, now_s: float) -> Any:
        h = self.home
        return mav.MAVLink_home_position_message(
            round(h.lat_deg * 1e7),
            round(h.lon_deg * 1e7),
            round(h.alt_amsl_m * 1000.0),
            0.0,
            0.0,
            0.0,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
            _us(now_s),
        )

    def altimeter_fault_truth(self, now_s: float) -> Any | None:
        """Simulator-only truth: NAMED_VALUE_FLOAT ``ALT_DELTA`` = the true altimeter fault
        delta [m] of the latest altimeter sample (detection ground truth, like SIM_STATE)."""
        deltas = self.vehicle.altimeter.truth.delta_m
        if not deltas:
            return None
        return mav.MAVLink_named_value_float_message(_ms(now_s), b"ALT_DELTA", float(deltas[-1]))

    def sim_state(self, now_s: float) -> Any:
        """Ground truth: attitude (NED/FRD), truth rates, specific force from the change of the
        true velocity since the previous SIM_STATE, geodetic position and NED velocity."""
        truth = self.vehicle.truth
        q_ned = quat_to_ned(truth.q_body_to_world)
        roll, pitch, yaw = quat_to_euler(q_ned)
        accel_world = np.zeros(3)
        if self._prev_vel is not None and now_s > self._prev_vel[0]:
            accel_world = (truth.vel_m_s - self._prev_vel[1]) / (now_s - self._prev_vel[0])
        self._prev_vel = (now_s, truth.vel_m_s)
        specific_world = accel_world + np.array([0.0, 0.0, self.gravity_m_s2])
        specific_body = _rotate_to_body(truth.q_body_to_world, specific_world)
        ax, ay, az = flu_to_frd(specific_body)
        gx, gy, gz = flu_to_frd(truth.rates_body_rad_s)
        geo = world_to_geodetic(truth.pos_m, self.home)
        vn, ve, vd = world_to_ned(truth.vel_m_s)
        return mav.MAVLink_sim_state_message(
            *q_ned,
            roll,
            pitch,
            yaw,
            ax,
            ay,
            az,
            gx,
            gy,
            gz,
            geo.lat_deg,
            geo.lon_deg,
            geo.alt_amsl_m,
            0.0,
            0.0,
            vn,
            ve,
            vd,
            round(geo.lat_deg * 1e7),
            round(geo.lon_deg * 1e7),
        )

    def autopilot_version(self, now_s: float) -> Any:
        p = self.personality
        return mav.MAVLink_autopilot_version_message(
            p.capabilities,
            _sw_version(p.name),
            0,
            0,
            0,
            [0] * 8,
            [0] * 8,
            [0] * 8,
            0,
            0,
            0x5349_544C_0000_0000 | self.sysid,  # "SITL" + system id
            [0] * 18,
        )


def _ms(t_s: float) -> int:
    return max(0, min(round(t_s * 1000.0), 0xFFFF_FFFF))


def _us(t_s: float) -> int:
    return max(0, round(t_s * 1e6))


def _rotate_to_body(q_body_to_world: np.ndarray, v_world: np.ndarray) -> np.ndarray:
    """R^T v for the body -> world rotation of ``q`` = [w, x, y, z]."""
    w, x, y, z = (float(c) for c in q_body_to_world)
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    return r.T @ v_world
