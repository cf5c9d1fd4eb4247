"""The sensor messages PX4's ``simulator_mavlink`` reads, encoded from the physics' state.

Units and frames as ``SimulatorMavlink.cpp`` decodes them:

- HIL_SENSOR: ``x/y/zacc`` specific force [m/s^2] and ``x/y/zgyro`` [rad/s] in body FRD,
  ``x/y/zmag`` [gauss] body FRD, ``abs_pressure`` [hPa] (PX4 multiplies by 100),
  ``pressure_alt`` [m], ``temperature`` [degC]; ``fields_updated`` says which groups are new
  (accel 0x7, gyro 0x38, mag 0x1C0, baro 0x1A00); ``id`` 0 is the IMU whose ``time_usec`` PX4's
  lock-step clock follows.
- HIL_GPS: ``lat``/``lon`` [degE7], ``alt`` [mm AMSL], ``eph``/``epv`` [cm], ``vel``, ``vn``,
  ``ve``, ``vd`` [cm/s], ``cog`` [cdeg], ``time_usec`` becomes the fix's UTC time.
- DISTANCE_SENSOR: ``current_distance``, ``min/max_distance`` [cm] (PX4 divides by 100),
  ``orientation`` MAV_SENSOR_ROTATION_PITCH_270 = downward, covariance 0 = unknown (EKF2 then
  uses EKF2_RNG_NOISE), signal quality 0 = unknown.

The project's world frame is z up (x north, y west) and its body frame FLU; the conversions
are :mod:`core.mavlink.frames`'.
"""

from __future__ import annotations

import math
from typing import Any

from pymavlink.dialects.v20 import common as mav

from core.mavlink.frames import GeoPoint, flip
from sitl.imu import isa_pressure_pa
from sitl.px4_sim.magnetic import EarthField
from sitl.rigid_body import world_to_body
from sitl.state import ImuSample

ACCEL_FIELDS = 0x7
GYRO_FIELDS = 0x38
MAG_FIELDS = 0x1C0
BARO_FIELDS = 0x1A00
GPS_UTC_EPOCH_US = 1_767_225_600_000_000
"""UTC time [us] of simulation time 0 in HIL_GPS (2026-01-01T00:00:00Z; deterministic)."""
GPS_EPH_M = 0.3
GPS_EPV_M = 0.4
GPS_SATELLITES = 12
RANGE_MIN_CM = 2
RANGE_MAX_CM = 500
COG_UNKNOWN = 65535
MIN_COG_SPEED_M_S = 0.05


def mag_body_frd(q_body_to_world: tuple[float, float, float, float], field: EarthField) -> tuple:
    """The earth field [gauss] seen in body FRD at attitude ``q`` (FLU -> world z up)."""
    n, e, d = field.ned_gauss()
    return flip(*world_to_body(q_body_to_world, flip(n, e, d)))


def hil_sensor(
    time_usec: int,
    imu: ImuSample,
    mag_frd_gauss: tuple[float, float, float] | None = None,
    pressure_pa: float | None = None,
    altitude_amsl_m: float = 0.0,
) -> Any:
    """HIL_SENSOR (id 0): accel and gyro from the IMU sample (FLU -> FRD); the magnetometer and
    barometer groups only when given (then flagged in ``fields_updated``)."""
    ax, ay, az = flip(*imu.accel_body_m_s2)
    gx, gy, gz = flip(*imu.gyro_body_rad_s)
    fields = ACCEL_FIELDS | GYRO_FIELDS
    mx = my = mz = 0.0
    if mag_frd_gauss is not None:
        mx, my, mz = mag_frd_gauss
        fields |= MAG_FIELDS
    hpa = 0.0
    if pressure_pa is not None:
        hpa = pressure_pa / 100.0
        fields |= BARO_FIELDS
    return mav.MAVLink_hil_sensor_message(
        time_usec, ax, ay, az, gx, gy, gz, mx, my, mz, hpa, 0.0, altitude_amsl_m,
        imu.temperature_c, fields, 0,
    )  # fmt: skip


def baro_pressure_pa(altitude_amsl_m: float, noise_pa: float = 0.0) -> float:
    """ISA static pressure [Pa] at the altitude [m AMSL] plus the barometer's noise [Pa]."""
    return isa_pressure_pa(altitude_amsl_m) + noise_pa


def hil_gps(
    time_usec: int,
    position: GeoPoint,
    vel_ned_m_s: tuple[float, float, float],
) -> Any:
    """HIL_GPS: a 3D fix at ``position`` moving at ``vel_ned_m_s`` [m/s], stamped UTC."""
    vn, ve, vd = vel_ned_m_s
    speed = math.hypot(vn, ve)
    cog = (
        round(math.degrees(math.atan2(ve, vn)) % 360.0 * 100.0) % 36000
        if speed >= MIN_COG_SPEED_M_S
        else COG_UNKNOWN
    )
    return mav.MAVLink_hil_gps_message(
        GPS_UTC_EPOCH_US + time_usec, 3,
        round(position.lat_deg * 1e7), round(position.lon_deg * 1e7),
        round(position.alt_amsl_m * 1000.0), round(GPS_EPH_M * 100), round(GPS_EPV_M * 100),
        round(speed * 100.0), round(vn * 100.0), round(ve * 100.0), round(vd * 100.0), cog,
        GPS_SATELLITES, 0, 0,
    )  # fmt: skip


def distance_sensor(time_boot_ms: int, range_m: float) -> Any:
    """DISTANCE_SENSOR, downward ultrasound: the range [m] rounded to whole cm (the message's
    unit), held within [RANGE_MIN_CM, RANGE_MAX_CM]."""
    cm = min(max(round(range_m * 100.0), RANGE_MIN_CM), RANGE_MAX_CM)
    return mav.MAVLink_distance_sensor_message(
        time_boot_ms & 0xFFFF_FFFF, RANGE_MIN_CM, RANGE_MAX_CM, cm,
        mav.MAV_DISTANCE_SENSOR_ULTRASOUND, 0, mav.MAV_SENSOR_ROTATION_PITCH_270, 0,
    )  # fmt: skip
