"""Snapshots the simulated vehicle hands out: true state, IMU sample, autopilot estimate.

World frame z up (x forward at take-off, y left); body frame FLU (x forward, y left, z up).
Quaternions are Hamilton ``[w, x, y, z]`` rotating body vectors into the world frame.
Snapshots are immutable copies: holding one never aliases the simulator's working state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plugins.base import FloatArray


@dataclass(frozen=True, slots=True)
class VehicleState:
    """True rigid-body state at ``t_s``.

    pos_m: centre of mass in the world [m]; vel_m_s: world velocity [m/s];
    q_body_to_world: attitude [w, x, y, z]; rates_body_rad_s: body angular rates [rad/s];
    motor_thrust_n: thrust of each rotor out of ground effect [N] (after motor lag).
    """

    t_s: float
    pos_m: FloatArray
    vel_m_s: FloatArray
    q_body_to_world: FloatArray
    rates_body_rad_s: FloatArray
    motor_thrust_n: FloatArray

    @property
    def euler_rad(self) -> tuple[float, float, float]:
        """(roll, pitch, yaw) [rad], ZYX convention."""
        return quat_to_euler(self.q_body_to_world)


@dataclass(frozen=True, slots=True)
class ImuSample:
    """One IMU reading: specific force and angular rate in the body frame, barometer.

    accel_body_m_s2: specific force (reads +g on z when at rest) [m/s^2];
    gyro_body_rad_s: [rad/s]; pressure_pa: static pressure [Pa]; temperature_c: [degC].
    """

    t_s: float
    accel_body_m_s2: FloatArray
    gyro_body_rad_s: FloatArray
    pressure_pa: float
    temperature_c: float


@dataclass(frozen=True, slots=True)
class AutopilotEstimate:
    """What the autopilot believes at ``t_s``.

    pos_m: x, y from an optical-flow-like estimate (truth + noise), z = altimeter reading (faulty);
    vel_m_s: x, y optical-flow-like, z inertial (y_i of thesis eq. 5.17);
    q_body_to_world: attitude [w, x, y, z]; yaw_rad: heading [rad].
    """

    t_s: float
    pos_m: FloatArray
    vel_m_s: FloatArray
    q_body_to_world: FloatArray
    yaw_rad: float


def quat_to_euler(q: FloatArray | tuple[float, ...]) -> tuple[float, float, float]:
    """(roll, pitch, yaw) [rad] of a [w, x, y, z] quaternion, ZYX convention."""
    w, x, y, z = (float(c) for c in q)
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def euler_to_quat(
    roll: FloatArray | float, pitch: FloatArray | float, yaw: FloatArray | float
) -> FloatArray:
    """[w, x, y, z] of ZYX Euler angles [rad], R = Rz(yaw) Ry(pitch) Rx(roll); the inverse of
    :func:`quat_to_euler`. Scalars give (4,), arrays of shape (N,) give (N, 4)."""
    cr, sr = np.cos(np.divide(roll, 2)), np.sin(np.divide(roll, 2))
    cp, sp = np.cos(np.divide(pitch, 2)), np.sin(np.divide(pitch, 2))
    cy, sy = np.cos(np.divide(yaw, 2)), np.sin(np.divide(yaw, 2))
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=-1,
    )


def vec(*values: float) -> FloatArray:
    """A fresh float64 array (the immutable snapshots are built with it)."""
    return np.array(values, dtype=np.float64)
