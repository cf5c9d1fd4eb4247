"""The project's 6-DOF vehicle as ArduPilot's JSON physics backend: servo outputs in, one
JSON state line out per frame.

The stepping, range and fault targets are :class:`sitl.firmware.physics.FirmwarePhysics`'s;
here the servo outputs become rotor thrust (:mod:`sitl.ardupilot_json.motors`) and the state
becomes the reply. One frame = one physics step of ``1 / frame_rate`` s (SIM_RATE_HZ).

Reply (``libraries/SITL/SIM_JSON.cpp`` parses it; keys must be followed directly by ``:``,
so the line is compact JSON framed by newlines): ``timestamp`` [s] physics time, ``imu.gyro``
[rad/s] and ``imu.accel_body`` [m/s^2] (specific force) in body FRD, ``position`` [m] and
``velocity`` [m/s] NED from the take-off point, ``quaternion`` [w, x, y, z] FRD -> NED, and
``rng_1`` [m]: the downward range along the body axis (the SITL rangefinder of the firmware).

Fault target ``baro``: the JSON interface has no barometer field, so the delta goes to the
firmware as SIM_BARO_GLITCH (:mod:`sitl.ardupilot_json.baro_glitch`).
"""

from __future__ import annotations

from typing import Any

from sitl.ardupilot_json.motors import PwmThrustCurve, thrust_fractions
from sitl.firmware.physics import FaultTarget, FirmwarePhysics


def _vec(values: tuple[float, ...] | list[float]) -> str:
    return "[" + ",".join(f"{v:.6f}" for v in values) + "]"


class JsonPhysics(FirmwarePhysics):
    """A seeded vehicle stepped one frame per servo packet. Build it, then :meth:`reset` with
    the firmware's frame rate before the first :meth:`step` (and after a firmware restart)."""

    def __init__(
        self,
        settings: Any,
        seed: int,
        curve: PwmThrustCurve | None = None,
        fault_target: FaultTarget = "rangefinder",
    ) -> None:
        super().__init__(settings, seed, fault_target)
        self.curve = curve if curve is not None else PwmThrustCurve()

    def step(self, pwm_us: tuple[int, ...] | list[int]) -> None:
        """One frame with the rotor commands of these servo outputs [us]."""
        self.step_fractions(thrust_fractions(pwm_us, self.curve))

    def reply_line(self) -> bytes:
        """The JSON state line for the frame just stepped (newline-framed, compact)."""
        v = self.require()
        b = v.body
        sample = v.imu
        gx, gy, gz = sample.gyro_body_rad_s
        ax, ay, az = sample.accel_body_m_s2
        rng = self.range_m()
        return (
            "\n{"
            f'"timestamp":{v.t_s:.9f},'
            f'"imu":{{"gyro":{_vec((gx, -gy, -gz))},"accel_body":{_vec((ax, -ay, -az))}}},'
            f'"position":{_vec((b.px, -b.py, -b.pz))},'
            f'"velocity":{_vec((b.vx, -b.vy, -b.vz))},'
            f'"quaternion":{_vec((b.qw, b.qx, -b.qy, -b.qz))},'
            f'"rng_1":{rng:.4f}'
            "}\n"
        ).encode("ascii")
