"""Simulated IMU: accelerometer (specific force), gyroscope and barometer with white noise.

Body frame FLU. Specific force is what an accelerometer reads: ``R^T (a_world + g e_z)``, so a
vehicle at rest reads ``(0, 0, +g)``. Pressure and temperature follow the ISA troposphere
from the true altitude (the barometer here is honest; GE-induced altimeter faults live in the
altimeter's fault plugin). Noise is drawn from the injected generator in blocks, so sampling
costs no numpy call per sample and the sequence depends only on the seed.
"""

from __future__ import annotations

import numpy as np

from sitl.rigid_body import RigidBody, world_to_body
from sitl.state import ImuSample, vec

SEA_LEVEL_PA = 101325.0
SEA_LEVEL_C = 15.0
LAPSE_K_M = 0.0065
_NOISE_BLOCK = 4096


def isa_pressure_pa(altitude_m: float) -> float:
    """ISA static pressure [Pa] at ``altitude_m`` above sea level (troposphere)."""
    return SEA_LEVEL_PA * (1.0 - 2.25577e-5 * altitude_m) ** 5.25588


class BlockNoise:
    """Standard-normal draws of width ``width``, fetched from ``rng`` a block at a time."""

    def __init__(self, rng: np.random.Generator, width: int) -> None:
        self._rng = rng
        self._width = width
        self._rows: list[list[float]] = []
        self._next = 0

    def draw(self) -> list[float]:
        """One row of ``width`` independent N(0, 1) samples."""
        if self._next == len(self._rows):
            self._rows = self._rng.standard_normal((_NOISE_BLOCK, self._width)).tolist()
            self._next = 0
        row = self._rows[self._next]
        self._next += 1
        return row


class Imu:
    """Accelerometer, gyroscope and barometer of the simulated autopilot."""

    def __init__(
        self,
        rng: np.random.Generator,
        accel_noise_m_s2: float,
        gyro_noise_rad_s: float,
        baro_noise_pa: float,
        gravity_m_s2: float,
    ) -> None:
        self._noise = BlockNoise(rng, 7)
        self._sa, self._sg, self._sp = accel_noise_m_s2, gyro_noise_rad_s, baro_noise_pa
        self._g = gravity_m_s2
        self.accel = [0.0, 0.0, gravity_m_s2]
        self.gyro = [0.0, 0.0, 0.0]
        self.pressure_pa = SEA_LEVEL_PA
        self.temperature_c = SEA_LEVEL_C
        self.t_s = 0.0

    def measure(self, t_s: float, body: RigidBody, ax: float, ay: float, az: float) -> None:
        """Sample at ``t_s`` given the body and its world acceleration (ax, ay, az) [m/s^2]."""
        n = self._noise.draw()
        q = (body.qw, body.qx, body.qy, body.qz)
        fx, fy, fz = world_to_body(q, (ax, ay, az + self._g))
        sa, sg = self._sa, self._sg
        self.accel[0] = fx + sa * n[0]
        self.accel[1] = fy + sa * n[1]
        self.accel[2] = fz + sa * n[2]
        self.gyro[0] = body.wx + sg * n[3]
        self.gyro[1] = body.wy + sg * n[4]
        self.gyro[2] = body.wz + sg * n[5]
        self.pressure_pa = isa_pressure_pa(body.pz) + self._sp * n[6]
        self.temperature_c = SEA_LEVEL_C - LAPSE_K_M * body.pz
        self.t_s = t_s

    def sample(self) -> ImuSample:
        """The latest reading as an immutable snapshot."""
        return ImuSample(
            t_s=self.t_s,
            accel_body_m_s2=vec(*self.accel),
            gyro_body_rad_s=vec(*self.gyro),
            pressure_pa=self.pressure_pa,
            temperature_c=self.temperature_c,
        )
