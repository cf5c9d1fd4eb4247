"""Lock-step with PX4 on HIL_SENSOR ``time_usec``: one frame = one sensor period.

PX4's clock is the ``time_usec`` of HIL_SENSOR id 0 (``SimulatorMavlink::handle_message_hil_sensor``
sets it and lets the lock-step scheduler run); every module then runs on that time and
``pwm_out_sim`` answers each IMU sample with one HIL_ACTUATOR_CONTROLS. So a frame is: apply the
latest controls, step the physics one sensor period, send the sensors stamped with the new
time. The server (:mod:`sitl.px4_sim.server`) waits for the controls between frames once the
first have come (as Gazebo's ``mavlink_interface`` does: not before, or PX4's start-up, which
waits for sensors, never finishes).

Sensor schedule at the default 250 Hz frame rate (PX4's IMU_INTEG_RATE in SITL): accel + gyro
every frame, magnetometer and barometer every :data:`MAG_BARO_EVERY` frames (50 Hz),
DISTANCE_SENSOR every :data:`RANGE_EVERY` (50 Hz), HIL_GPS every :data:`GPS_EVERY` (10 Hz).
GPS: the vehicle's own x-y estimate (truth + optical-flow-like noise, standing in indoors for
the Bebop's drift-free x-y), true altitude and vertical velocity. Barometer: ISA pressure at
the home altitude plus :meth:`FirmwarePhysics.baro_altitude_m` (the fault with the ``baro``
target) plus the IMU barometer's noise.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mav

from core.mavlink.frames import GeoPoint, flip, world_to_geodetic
from sitl.firmware.physics import FirmwarePhysics
from sitl.imu import isa_pressure_pa
from sitl.px4_sim.actuators import ActuatorControls, decode_controls
from sitl.px4_sim.magnetic import EarthField
from sitl.px4_sim.sensors import (
    baro_pressure_pa,
    distance_sensor,
    hil_gps,
    hil_sensor,
    mag_body_frd,
)

FRAME_RATE_HZ = 250
MAG_BARO_EVERY = 5
MAG_NOISE_GAUSS = 0.001
"""White noise of each magnetometer axis: PX4's sensor validator flags a value that never
changes as STALE ("MAG #0 failed: STALE!" on real PX4 with a noiseless field at rest)."""
RANGE_EVERY = 5
GPS_EVERY = 25
MAG_SEED_TAG = 0x4D4147  # the magnetometer noise's own stream of the seed


@dataclass(slots=True)
class LockstepStats:
    """What the stepper saw since start."""

    frames: int = 0
    controls: int = 0
    stale_controls: int = 0
    timeouts: int = 0
    resets: int = 0
    armed_frames: int = 0

    def summary(self) -> str:
        return " ".join(f"{f.name}={getattr(self, f.name)}" for f in fields(self))


class Px4Stepper:
    """Turns PX4's actuator controls into physics frames and frames into sensor messages."""

    def __init__(
        self,
        physics: FirmwarePhysics,
        home: GeoPoint,
        field: EarthField,
        thr_mdl_fac: float = 0.0,
        frame_rate_hz: int = FRAME_RATE_HZ,
        substeps: int = 4,
    ) -> None:
        if 1_000_000 % frame_rate_hz:
            raise ValueError(f"frame rate {frame_rate_hz} Hz: the period must be whole us")
        self.physics = physics
        self.home = home
        self.field = field
        self.thr_mdl_fac = thr_mdl_fac
        self.frame_rate_hz = frame_rate_hz
        self.substeps = substeps
        self.period_us = 1_000_000 // frame_rate_hz
        self.stats = LockstepStats()
        self._mag_rng = np.random.default_rng([physics.seed, MAG_SEED_TAG])
        self.frame = 0
        self.latest: ActuatorControls | None = None
        self._fractions: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)

    @property
    def time_usec(self) -> int:
        """PX4's time [us] after the last frame (0 before the first)."""
        return self.frame * self.period_us

    @property
    def has_controls(self) -> bool:
        """True once PX4 answered with actuator controls (then every frame waits for them)."""
        return self.latest is not None

    def reset(self) -> None:
        """A fresh vehicle and clock for a new PX4 connection (the firmware restarted)."""
        if self.physics.vehicle is not None:
            self.stats.resets += 1
        self.physics.reset(self.frame_rate_hz, self.substeps)
        self._mag_rng = np.random.default_rng([self.physics.seed, MAG_SEED_TAG])
        self.frame = 0
        self.latest = None
        self._fractions = (0.0, 0.0, 0.0, 0.0)

    def handle(self, msg: Any) -> bool:
        """Take one message from PX4; True if it was the answer to the latest sensors
        (actuator controls stamped with the current time). Older controls (answers to frames
        sent ahead before PX4's first answer) are applied too, but counted as stale."""
        if msg.get_msgId() != mav.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS:
            return False  # HEARTBEAT, COMMAND_LONG (HIL_STATE_QUATERNION request): not needed
        controls = decode_controls(msg, self.thr_mdl_fac)
        self.stats.controls += 1
        self.latest = controls
        self._fractions = controls.fractions
        if controls.time_usec < self.time_usec:
            self.stats.stale_controls += 1
            return False
        return True

    def advance(self) -> list[Any]:
        """One frame with the latest controls; the sensor messages for the new time."""
        self.physics.step_fractions(self._fractions)
        self.frame += 1
        self.stats.frames += 1
        if self.latest is not None and self.latest.armed:
            self.stats.armed_frames += 1
        return self.sensor_messages()

    def sensor_messages(self) -> list[Any]:
        """The messages due at the current frame (HIL_SENSOR always first)."""
        v = self.physics.require()
        b = v.body
        k, t_us = self.frame, self.time_usec
        imu = v.imu
        mag = pressure = None
        alt_amsl = self.home.alt_amsl_m + self.physics.baro_altitude_m()
        if k % MAG_BARO_EVERY == 0:
            mx, my, mz = mag_body_frd((b.qw, b.qx, b.qy, b.qz), self.field)
            nx, ny, nz = self._mag_rng.normal(0.0, MAG_NOISE_GAUSS, 3).tolist()
            mag = (mx + nx, my + ny, mz + nz)
            baro_noise = imu.pressure_pa - isa_pressure_pa(b.pz)  # the IMU barometer's draw
            pressure = baro_pressure_pa(alt_amsl, baro_noise)
        out = [hil_sensor(t_us, imu, mag, pressure, alt_amsl)]
        if k % RANGE_EVERY == 0:
            out.append(distance_sensor(t_us // 1000, self.physics.range_m()))
        if k % GPS_EVERY == 0:
            est = v.estimate
            pos = np.array([est.pos_m[0], est.pos_m[1], b.pz])
            vel_ned = flip(float(est.vel_m_s[0]), float(est.vel_m_s[1]), b.vz)
            out.append(hil_gps(t_us, world_to_geodetic(pos, self.home), vel_ned))
        return out
