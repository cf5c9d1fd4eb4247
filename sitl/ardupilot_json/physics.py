"""The project's 6-DOF vehicle as ArduPilot's JSON physics backend: servo outputs in, one
JSON state line out per frame.

The vehicle is :class:`sitl.vehicle.SimVehicle` (rigid body, X rotors with motor lag and
per-rotor ground effect over the world's height map, altimeter with its fault plugin, IMU); it
stays disarmed, so its own inner loops never run: the firmware's servo outputs set the rotor
commands directly (:mod:`sitl.ardupilot_json.motors`). One frame = one physics step of
``1 / frame_rate`` s (the firmware's SIM_RATE_HZ).

Reply (``libraries/SITL/SIM_JSON.cpp`` parses it; keys must be followed directly by ``:``,
so the line is compact JSON framed by newlines): ``timestamp`` [s] physics time, ``imu.gyro``
[rad/s] and ``imu.accel_body`` [m/s^2] (specific force) in body FRD, ``position`` [m] and
``velocity`` [m/s] NED from the take-off point, ``quaternion`` [w, x, y, z] FRD -> NED, and
``rng_1`` [m]: the downward range along the body axis (the SITL rangefinder of the firmware).

Fault target ``rangefinder``: rng_1 carries the altimeter fault (``altimeter.fault``, e.g.
stochastic_ge): ``rng_1 = (h + delta + noise) / cos(tilt)``. Target ``baro``: rng_1 is the
true range and :attr:`fault_delta_m` is meant for the firmware's barometer (see
:mod:`sitl.ardupilot_json.baro_glitch`). Either way the true delta is in the altimeter truth.
"""

from __future__ import annotations

from typing import Any, Literal

from sitl.ardupilot_json.motors import PwmThrustCurve, rotor_commands_n
from sitl.vehicle import SimVehicle

FaultTarget = Literal["rangefinder", "baro"]
ALTIMETER_RATE_HZ = 100.0
"""Approximate rate at which the altimeter (and so rng_1 and its fault) is sampled."""
HOVER_MAX_VZ_M_S = 0.1
"""Frames airborne with |vz| below this [m/s] count as hover for :attr:`hover_thrust`."""
MIN_TILT_COS = 0.1
"""Beyond ~84 deg of tilt the range reading is held at h / 0.1 instead of diverging."""


def _vec(values: tuple[float, ...] | list[float]) -> str:
    return "[" + ",".join(f"{v:.6f}" for v in values) + "]"


class JsonPhysics:
    """A seeded vehicle stepped one frame per servo packet. Build it, then :meth:`reset` with
    the firmware's frame rate before the first :meth:`step` (and after a firmware restart)."""

    def __init__(
        self,
        settings: Any,
        seed: int,
        curve: PwmThrustCurve | None = None,
        fault_target: FaultTarget = "rangefinder",
    ) -> None:
        if settings.vehicle.dynamics != "rigid_body":
            raise ValueError("the JSON physics backend needs vehicle.dynamics: rigid_body")
        if fault_target not in ("rangefinder", "baro"):
            raise ValueError(f"fault target must be rangefinder or baro, got {fault_target!r}")
        self._settings = settings.model_copy(deep=True)
        self.seed = int(seed)
        self.curve = curve if curve is not None else PwmThrustCurve()
        self.fault_target = fault_target
        self.frame_rate_hz = 0
        self.vehicle: SimVehicle | None = None
        self._hover = [0, 0.0, 0.0]  # frames, sum of thrust fractions, same x GE ratio

    def reset(self, frame_rate_hz: int) -> None:
        """A fresh vehicle (same seed, so the same noise and faults) at rest on the floor,
        stepped every ``1 / frame_rate_hz`` s."""
        if not 50 <= frame_rate_hz <= 10_000:
            raise ValueError(f"frame rate {frame_rate_hz} Hz outside 50..10000")
        s = self._settings.model_copy(deep=True)
        s.clock.physics_dt_s = 1.0 / frame_rate_hz
        divisor = max(1, round(frame_rate_hz / ALTIMETER_RATE_HZ))
        s.inner_loop.rate_hz = frame_rate_hz / divisor
        s.inner_loop.attitude_rate_hz = frame_rate_hz / divisor
        self.vehicle = SimVehicle.from_settings(s, self.seed)
        self.frame_rate_hz = frame_rate_hz

    def _require(self) -> SimVehicle:
        if self.vehicle is None:
            raise RuntimeError("JsonPhysics.reset(frame_rate_hz) must come before step()")
        return self.vehicle

    def step(self, pwm_us: tuple[int, ...] | list[int]) -> None:
        """One frame with the rotor commands of these servo outputs [us]."""
        v = self._require()
        v.rotors.command_n[:] = rotor_commands_n(pwm_us, self.curve, v.rotors.max_thrust_n)
        v.step(1)
        v.measure_imu()
        if not v.on_ground and abs(v.body.vz) < HOVER_MAX_VZ_M_S:
            fraction = sum(v.rotors.command_n) / (4.0 * v.rotors.max_thrust_n)
            ratio = sum(v.ground_effect_ratios) / 4.0
            h = self._hover
            h[0], h[1], h[2] = h[0] + 1, h[1] + fraction, h[2] + fraction * ratio

    @property
    def hover_thrust(self) -> tuple[float, float, int]:
        """Mean thrust command as a fraction of the maximum over the hover frames (airborne,
        |vz| < 0.1 m/s) as the firmware commanded it, the same times the ground-effect ratio
        (1 / thrust_to_weight when thrust balances the weight), and the frame count."""
        n, f, fr = self._hover
        return (f / n, fr / n, n) if n else (float("nan"), float("nan"), 0)

    @property
    def fault_delta_m(self) -> float:
        """The true altimeter fault [m] of the latest altimeter sample (0 before the first)."""
        deltas = self._require().altimeter.truth.delta_m
        return float(deltas[-1]) if deltas else 0.0

    def range_m(self) -> float:
        """rng_1 [m]: downward range along body -z, faulty when the target is the rangefinder."""
        v = self._require()
        b = v.body
        surface = v.world.surface_m(b.px, b.py)
        height = b.pz - surface
        if self.fault_target == "rangefinder" and v.altimeter.truth.delta_m:
            height = v.estimate.pos_m[2] - surface  # the altimeter reading: truth + delta + noise
        return max(height, 0.0) / max(b.tilt_cos(), MIN_TILT_COS)

    def reply_line(self) -> bytes:
        """The JSON state line for the frame just stepped (newline-framed, compact)."""
        v = self._require()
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

    @property
    def hover_throttle(self) -> float:
        """Thrust fraction per rotor that holds the vehicle out of ground effect (what
        ArduCopter's MOT_THST_HOVER should learn): weight / (4 T_max)."""
        return 1.0 / self._settings.vehicle.thrust_to_weight
