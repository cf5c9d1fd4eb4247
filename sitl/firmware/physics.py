"""The project's 6-DOF vehicle driven by a firmware's motor outputs, one frame at a time.

The vehicle is :class:`sitl.vehicle.SimVehicle` (rigid body, X rotors with motor lag and
per-rotor ground effect over the world's height map, altimeter with its fault plugin, IMU); it
stays disarmed, so its own inner loops never run: the firmware's outputs set the rotor thrust
commands directly. One frame = ``substeps`` physics steps of ``1 / (frame_rate * substeps)`` s
(the firmware's sensor period split into physics steps); the IMU is sampled at the end of every
frame.

Fault targets (where the altimeter fault, ``altimeter.fault``, e.g. stochastic_ge, reaches the
firmware): ``rangefinder``: the downward range reads the altimeter reading,
``(h + delta + noise) / cos(tilt)``; ``baro``: the range is true and the barometer reads the
altitude plus :attr:`FirmwarePhysics.fault_delta_m` (how depends on the firmware's interface).
Either way the true delta is in the altimeter truth.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

from sitl.vehicle import SimVehicle

FaultTarget = Literal["rangefinder", "baro"]
FAULT_TARGETS: tuple[FaultTarget, ...] = ("rangefinder", "baro")
ALTIMETER_RATE_HZ = 100.0
"""Approximate rate at which the altimeter (and so the range and its fault) is sampled."""
HOVER_MAX_VZ_M_S = 0.1
"""Frames airborne with |vz| below this [m/s] count as hover for :attr:`hover_thrust`."""
MIN_TILT_COS = 0.1
"""Beyond ~84 deg of tilt the range reading is held at h / 0.1 instead of diverging."""


class FirmwarePhysics:
    """A seeded vehicle stepped one frame per firmware output. Build it, then :meth:`reset`
    with the firmware's frame rate before the first :meth:`step` (and after a restart)."""

    def __init__(self, settings: Any, seed: int, fault_target: FaultTarget = "rangefinder") -> None:
        if settings.vehicle.dynamics != "rigid_body":
            raise ValueError("the firmware physics needs vehicle.dynamics: rigid_body")
        if fault_target not in FAULT_TARGETS:
            raise ValueError(f"fault target must be rangefinder or baro, got {fault_target!r}")
        self._settings = settings.model_copy(deep=True)
        self.seed = int(seed)
        self.fault_target = fault_target
        self.frame_rate_hz = 0
        self.substeps = 1
        self.vehicle: SimVehicle | None = None
        self._hover: list[float] = [0, 0.0, 0.0]  # frames, sum of thrust fractions, same x GE ratio

    def reset(self, frame_rate_hz: int, substeps: int = 1) -> None:
        """A fresh vehicle (same seed, so the same noise and faults) at rest on the floor, a
        frame every ``1 / frame_rate_hz`` s made of ``substeps`` physics steps."""
        if not 50 <= frame_rate_hz <= 10_000:
            raise ValueError(f"frame rate {frame_rate_hz} Hz outside 50..10000")
        if not 1 <= substeps <= 100:
            raise ValueError(f"substeps {substeps} outside 1..100")
        s = self._settings.model_copy(deep=True)
        physics_hz = frame_rate_hz * substeps
        s.clock.physics_dt_s = 1.0 / physics_hz
        divisor = max(1, round(physics_hz / ALTIMETER_RATE_HZ))
        s.inner_loop.rate_hz = physics_hz / divisor
        s.inner_loop.attitude_rate_hz = physics_hz / divisor
        self.vehicle = SimVehicle.from_settings(s, self.seed)
        self.frame_rate_hz, self.substeps = frame_rate_hz, substeps

    def require(self) -> SimVehicle:
        """The vehicle; RuntimeError before the first :meth:`reset`."""
        if self.vehicle is None:
            raise RuntimeError("reset(frame_rate_hz) must come before step()")
        return self.vehicle

    def step_fractions(self, fractions: Sequence[float]) -> None:
        """One frame with each project rotor's thrust command as a fraction of its maximum
        (clipped to [0, 1]), in the project's rotor order."""
        v = self.require()
        t_max = v.rotors.max_thrust_n
        v.rotors.command_n[:] = [t_max * min(max(float(f), 0.0), 1.0) for f in fractions[:4]]
        v.step(self.substeps)
        v.measure_imu()
        if not v.on_ground and abs(v.body.vz) < HOVER_MAX_VZ_M_S:
            fraction = sum(v.rotors.command_n) / (4.0 * t_max)
            ratio = sum(v.ground_effect_ratios) / 4.0
            h = self._hover
            h[0], h[1], h[2] = h[0] + 1, h[1] + fraction, h[2] + fraction * ratio

    @property
    def hover_thrust(self) -> tuple[float, float, int]:
        """Mean thrust command as a fraction of the maximum over the hover frames (airborne,
        |vz| < 0.1 m/s) as the firmware commanded it, the same times the ground-effect ratio
        (1 / thrust_to_weight when thrust balances the weight), and the frame count."""
        n, f, fr = self._hover
        return (f / n, fr / n, int(n)) if n else (float("nan"), float("nan"), 0)

    @property
    def fault_delta_m(self) -> float:
        """The true altimeter fault [m] of the latest altimeter sample (0 before the first)."""
        deltas = self.require().altimeter.truth.delta_m
        return float(deltas[-1]) if deltas else 0.0

    def range_m(self) -> float:
        """Downward range [m] along body -z, faulty when the target is the rangefinder."""
        v = self.require()
        b = v.body
        surface = v.world.surface_m(b.px, b.py)
        height = b.pz - surface
        if self.fault_target == "rangefinder" and v.altimeter.truth.delta_m:
            height = v.estimate.pos_m[2] - surface  # the altimeter reading: truth + delta + noise
        return max(height, 0.0) / max(b.tilt_cos(), MIN_TILT_COS)

    def baro_altitude_m(self) -> float:
        """Altitude [m, world z] the barometer should read: true, plus the fault delta when the
        target is the barometer."""
        z = self.require().body.pz
        return z + self.fault_delta_m if self.fault_target == "baro" else z

    @property
    def hover_throttle(self) -> float:
        """Thrust fraction per rotor that holds the vehicle out of ground effect (what the
        firmware's hover thrust should learn): weight / (4 T_max)."""
        return 1.0 / self._settings.vehicle.thrust_to_weight
