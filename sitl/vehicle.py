"""The simulated quadrotor: 6-DOF rigid body, X rotors with ground effect, sensors and the inner
loops of an off-the-shelf autopilot. World frame z up (NED only at the MAVLink boundary).

Public API (the MAVLink endpoint builds on exactly this)::

    vehicle = SimVehicle.from_settings(settings, seed)   # or make_vehicle(settings, seed)
    vehicle.t_s, vehicle.dt_s        # simulation time and physics step [s]
    vehicle.truth                    # VehicleState snapshot (sitl.state)
    vehicle.armed, vehicle.on_ground
    vehicle.arm(); vehicle.disarm(forced=False)   # disarm in the air needs forced=True
    vehicle.set_velocity_target(vel_world_m_s, yaw_rate_rad_s=0.0)  # vz tracked on the altimeter
    vehicle.step(n=1)                # n physics steps; the loops run at their own rates
    vehicle.altimeter                # sitl.altimeter.Altimeter: .published (t_s, y_r) or None
                                     #   before the first sample, .truth (true fault log)
    vehicle.imu                      # latest ImuSample (specific force, gyro, baro)
    vehicle.estimate                 # AutopilotEstimate: what the autopilot believes: xy
                                     #   truth + noise (optical-flow-like), z the faulty
                                     #   altimeter reading, vz inertial (truth)
    vehicle.range_m                  # downward range reading [m] (geometric, along body -z)
    vehicle.hover_at(pos_m)          # start armed and hovering at pos_m (scenarios, tests)
    vehicle.measure_imu()            # sample the IMU at the current state (external autopilot)
    vehicle.ground_effect_ratios     # per-rotor thrust ratio of the last physics step
    vehicle.thrust_over_weight       # rotor thrust (GE included) / weight: the altimeter
                                     #   fault's rotor wash (0 parked, 1 in hover)

Timing: physics every ``clock.physics_dt_s`` (RK4; rotor thrust lag solved exactly over a
step); IMU, attitude and rate loops every ``inner_loop.attitude_rate_hz``; altimeter reading,
estimate, vertical PI on the altimeter (thesis eq. 5.23) and horizontal velocity PI every
``inner_loop.rate_hz``. Both loop periods must be whole multiples of the physics step.

Ground effect: each rotor's thrust is scaled by the ground-effect plugin's ratio at its hub's
height above the surface directly below it (floor or a box of :mod:`sitl.world`), refreshed
every physics step and held over it, so a vehicle half over a table edge gets a torque.
Effects (``settings.effects``, :mod:`plugins.effects`, by plugin family): ``drag`` adds its
world force (refreshed every physics step), ``ceiling_effect`` scales each rotor's thrust by its
hub's clearance to ``world.ceiling_m``, ``thrust_scale_drift`` scales every rotor's thrust with
time, ``actuator_lag`` lags the rotor commands (on top of the motor lag) and ``latency``
delays the altimeter reading the autopilot uses. Other families are rejected with an error.
Rotor wash: the altimeter fault gets the rotors' thrust over the weight through a first-order
lag of ``WASH_LAG_S`` (``AltimeterContext.thrust_over_weight``): no GE pressure fault on a
parked or disarmed vehicle, the full fault in hover (``hover_at`` starts with the wash on).
Ground contact: the centre of mass cannot sink below ``vehicle.rest_height_m`` above the
surface below; while pressed onto it the vehicle rests level with zero velocity, and the
velocity loops idle until a climb is commanded (see :mod:`sitl.velocity_control`). Box sides
are not obstacles: flying into one lifts the vehicle onto its top.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from core.vertical_pi import VerticalVelocityPI
from plugins.base import RotorGeometry
from plugins.effects import EFFECTS
from plugins.faults import ALTIMETER_FAULTS
from plugins.ground_effect import GROUND_EFFECTS
from plugins.registry import takes_keyword
from sitl.altimeter import Altimeter
from sitl.attitude_control import AttitudeController, yaw_of
from sitl.imu import BlockNoise, Imu
from sitl.reduced_z import ReducedZVehicle
from sitl.rigid_body import RigidBody
from sitl.rotors import RotorSet
from sitl.state import AutopilotEstimate, ImuSample, VehicleState, vec
from sitl.velocity_control import VelocityController
from sitl.world import World

NO_FORCE = (0.0, 0.0, 0.0)
WASH_LAG_S = 0.5
"""Time constant [s] of the rotor wash under the vehicle behind the thrust (first order): the
wake takes several transit times (hub to floor at the induced velocity, ~0.06 s for the Bebop 2
at 0.3 m) to build the pressurised cushion, so the GE altimeter fault follows the mean thrust,
not the attitude loop's thrust jitter (std 0.21 of the weight at 100 Hz in the rigid-body
hold; multiplied in unfiltered it made the altimeter noisy: bebop-hover rigid_body PD RMSE
0.032 -> 0.152 m; 0.1-2 s all give 0.032-0.033 m)."""


def steps_per_period(rate_hz: float, dt_s: float, key: str) -> int:
    """Physics steps in one period of a loop at ``rate_hz``; ValueError naming ``key`` if the
    period is not a whole multiple of the physics step."""
    ratio = 1.0 / (rate_hz * dt_s)
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-6 * ratio:
        raise ValueError(
            f"{key} = {rate_hz} Hz: its period must be a whole multiple of "
            f"clock.physics_dt_s = {dt_s} s"
        )
    return n


class SimVehicle:
    """A quadrotor that flies like an autopilot in velocity mode over an altimeter that GE
    corrupts. Build it with :meth:`from_settings`."""

    def __init__(self, settings: Any, rng: np.random.Generator) -> None:
        v, inner = settings.vehicle, settings.inner_loop
        self.dt_s = float(settings.clock.physics_dt_s)
        self._inner_div = steps_per_period(inner.rate_hz, self.dt_s, "inner_loop.rate_hz")
        self._att_div = steps_per_period(
            inner.attitude_rate_hz, self.dt_s, "inner_loop.attitude_rate_hz"
        )
        imu_rng, alt_rng, est_rng = rng.spawn(3)
        self.world = World(settings.world)
        self.body = RigidBody(v.mass_kg, tuple(v.inertia_kg_m2), v.gravity_m_s2)
        self.rotors = RotorSet(v)
        geometry = v.geometry
        self.ground_effect = GROUND_EFFECTS.create(
            settings.ground_effect.name, geometry=geometry, **settings.ground_effect.params
        )
        fault = ALTIMETER_FAULTS.create(
            settings.altimeter.fault.name, **settings.altimeter.fault.params
        )
        self.altimeter = Altimeter(settings.altimeter, fault, v.rotor_radius_m, alt_rng)
        self._imu = Imu(
            imu_rng, v.imu_accel_noise_m_s2, v.imu_gyro_noise_rad_s, v.baro_noise_pa, v.gravity_m_s2
        )
        self._est_noise = BlockNoise(est_rng, 4)
        self._flow_pos_sd = inner.flow_pos_noise_m
        self._flow_vel_sd = inner.flow_vel_noise_m_s
        self.velocity = VelocityController(inner, v)
        self.attitude = AttitudeController(inner)
        self._mass_kg, self._g = v.mass_kg, v.gravity_m_s2
        self._rest_m = v.rest_height_m
        self.effects = VehicleEffects(
            settings.effects, geometry, self.world.ceiling_m, self.rotors.hover_thrust_n
        )
        self._decay_half, self._decay_full = self.rotors.decays(self.dt_s)
        self._ratios = [1.0, 1.0, 1.0, 1.0]
        self._wash = 0.0  # thrust / weight through the wash lag: the altimeter fault's scale
        self._impact_dv = [0.0, 0.0, 0.0]  # touchdown velocity changes since the IMU sample
        self._imu_t_s = 0.0
        self._ext_force_n = NO_FORCE
        self._k = 0
        self._target = (0.0, 0.0, 0.0)
        self._yaw_rate_rad_s = 0.0
        self.armed = False
        self.on_ground = True
        self.body.pz = self.world.surface_m(0.0, 0.0) + self._rest_m
        b = self.body
        self._est = [b.px, b.py, b.pz, 0.0, 0.0, 0.0]
        self._est_t_s = 0.0
        self.range_m = self._rest_m

    @classmethod
    def from_settings(cls, settings: Any, seed: int) -> SimVehicle:
        """A vehicle resting disarmed at the origin; all noise drawn from ``seed``."""
        return cls(settings, np.random.default_rng(seed))

    # -- commands ---------------------------------------------------------------------------

    def arm(self) -> None:
        """Start the inner loops (holding the current heading) with the rotors at idle."""
        if self.armed:
            return
        self.armed = True
        self.velocity.reset()
        b = self.body
        self.attitude.reset(yaw_of(b.qw, b.qx, b.qy, b.qz))

    def disarm(self, forced: bool = False) -> None:
        """Stop the rotors. Refused in the air (RuntimeError) unless ``forced``."""
        if not self.on_ground and not forced:
            raise RuntimeError("refusing to disarm in the air (use forced=True to cut motors)")
        self.armed = False
        for i in range(4):
            self.rotors.command_n[i] = 0.0

    def set_velocity_target(
        self, vel_world_m_s: Sequence[float], yaw_rate_rad_s: float = 0.0
    ) -> None:
        """World-frame velocity target [m/s] (z up) and yaw rate [rad/s], clipped to the limits
        ``inner_loop.max_vxy_m_s``, ``max_vz_m_s`` and ``max_yaw_rate_deg_s``."""
        vx, vy, vz = (float(c) for c in vel_world_m_s)
        if not all(math.isfinite(c) for c in (vx, vy, vz, yaw_rate_rad_s)):
            raise ValueError("velocity target and yaw rate must be finite")
        self._target = self.velocity.clip_target(vx, vy, vz)
        self._yaw_rate_rad_s = float(yaw_rate_rad_s)

    def hover_at(self, pos_m: Sequence[float], yaw_rad: float = 0.0) -> None:
        """Place the vehicle armed, level and at rest at ``pos_m``, rotors at the thrust that
        holds it there in ground effect (and the vertical PI trimmed to match)."""
        b = self.body
        b.px, b.py, b.pz = (float(c) for c in pos_m)
        b.vx = b.vy = b.vz = 0.0
        b.wx = b.wy = b.wz = 0.0
        b.set_attitude(math.cos(0.5 * yaw_rad), 0.0, 0.0, math.sin(0.5 * yaw_rad))
        self.on_ground = False
        self._contact()
        self.armed = False
        self.arm()
        self._target = (0.0, 0.0, 0.0)
        self._yaw_rate_rad_s = 0.0
        self._ratios = self._ground_effect_ratios()
        mean_ratio = sum(self._ratios) / len(self._ratios)
        self.velocity.reset(trim_accel_m_s2=self._g / mean_ratio - self._g)
        r = self.rotors
        for i in range(4):
            r.thrust_n[i] = r.command_n[i] = r.hover_thrust_n / mean_ratio
        self.effects.start_commands_at(r.command_n)
        self._wash = 1.0

    # -- simulation ---------------------------------------------------------------------------

    @property
    def t_s(self) -> float:
        """Simulation time [s] (step count times the physics step, no accumulated rounding)."""
        return self._k * self.dt_s

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps, running the loops when their periods come up."""
        inner_div, att_div = self._inner_div, self._att_div
        for _ in range(n):
            k = self._k
            if k % inner_div == 0:
                self._inner_tick()
            if k % att_div == 0:
                self._attitude_tick()
            self._physics_step()
            self._k = k + 1

    def _physics_step(self) -> None:
        b, r = self.body, self.rotors
        self._ratios = self._ground_effect_ratios()
        wrench_a, wrench_b = r.wrench_profile(self._ratios)
        if self.effects.drag:
            self._ext_force_n = self.effects.force_n(b.vx, b.vy, b.vz)
        b.step(self.dt_s, wrench_a, wrench_b, self._decay_half, self._decay_full, self._ext_force_n)
        r.advance_motors(self._decay_full)
        self._contact()

    def _ground_effect_ratios(self) -> list[float]:
        """Thrust ratio of each rotor at its hub's height above the surface below it."""
        b = self.body
        qw, qx, qy, qz = b.qw, b.qx, b.qy, b.qz
        # Rows of the rotation matrix needed for hub positions p + R (x_i, y_i, 0).
        r20, r21 = 2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx)
        heights: list[float] = []
        if self.world.has_boxes:
            r00, r01 = 1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy - qw * qz)
            r10, r11 = 2.0 * (qx * qy + qw * qz), 1.0 - 2.0 * (qx * qx + qz * qz)
            surface = self.world.surface_m
            for x, y in self.rotors.positions_body_m:
                hx = b.px + r00 * x + r01 * y
                hy = b.py + r10 * x + r11 * y
                heights.append(b.pz + r20 * x + r21 * y - surface(hx, hy))
        else:
            for x, y in self.rotors.positions_body_m:
                heights.append(b.pz + r20 * x + r21 * y)
        speed = math.hypot(b.vx, b.vy)
        ratios: list[float] = self.ground_effect.thrust_ratio(heights, speed).tolist()
        if self.effects.scales_thrust:
            hub_z = [b.pz + r20 * x + r21 * y for x, y in self.rotors.positions_body_m]
            self.effects.scale_thrust(ratios, self.t_s, hub_z, speed)
        return ratios

    def _contact(self) -> None:
        """Keep the body on or above the surface below it; rest level when pressed onto it."""
        b = self.body
        floor = self.world.surface_m(b.px, b.py) + self._rest_m
        if b.pz > floor:
            self.on_ground = False
            return
        b.pz = floor
        if b.vz > 0.0:  # lifting off from exactly the surface
            self.on_ground = False
            return
        if not self.on_ground:  # touchdown: the floor takes the body's speed away
            dv = self._impact_dv
            dv[0], dv[1], dv[2] = dv[0] - b.vx, dv[1] - b.vy, dv[2] - b.vz
        self.on_ground = True
        b.vx = b.vy = b.vz = 0.0
        b.wx = b.wy = b.wz = 0.0
        yaw = yaw_of(b.qw, b.qx, b.qy, b.qz)
        b.qw, b.qx, b.qy, b.qz = math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)

    def _acceleration(self) -> tuple[float, float, float]:
        """World acceleration [m/s^2] from the current rotor thrust and the external force of
        the last step (0 when resting)."""
        if self.on_ground:
            return NO_FORCE
        b = self.body
        fm, im = self._thrust_n() / self._mass_kg, 1.0 / self._mass_kg
        ex, ey, ez = self._ext_force_n
        return (
            2.0 * fm * (b.qx * b.qz + b.qw * b.qy) + ex * im,
            2.0 * fm * (b.qy * b.qz - b.qw * b.qx) + ey * im,
            fm * b.tilt_cos() + ez * im - self._g,
        )

    def _attitude_tick(self) -> None:
        b = self.body
        self._measure_imu()
        if not self.armed:
            return
        thrust, tx, ty, tz = self.attitude.update(
            self._att_div * self.dt_s, (b.qw, b.qx, b.qy, b.qz), self._imu.gyro
        )
        self.rotors.mix(thrust, tx, ty, tz)
        if self.effects.actuator_lag:
            self.effects.lag_commands(self.rotors.command_n, self._att_div * self.dt_s)

    def _inner_tick(self) -> None:
        """Altimeter, estimate and the velocity loops (``inner_loop.rate_hz``)."""
        b = self.body
        t = self.t_s
        surface = self.world.surface_m(b.px, b.py)
        period = self._inner_div * self.dt_s
        self._wash += (self.thrust_over_weight - self._wash) * -math.expm1(-period / WASH_LAG_S)
        y_r = self.altimeter.sample(t, b.pz, surface, b.vz, self._wash)
        if self.effects.latency:
            y_r = self.effects.delay(t, y_r)
        self.range_m = (b.pz - surface) / max(b.tilt_cos(), 1e-3)
        n = self._est_noise.draw()
        sp, sv = self._flow_pos_sd, self._flow_vel_sd
        est = self._est
        est[0], est[1] = b.px + sp * n[0], b.py + sp * n[1]
        est[2], est[3] = y_r, b.vx + sv * n[2]
        est[4], est[5] = b.vy + sv * n[3], b.vz
        self._est_t_s = t
        if not self.armed:
            return
        thrust = self.velocity.update(
            self._inner_div * self.dt_s, self._target, (est[3], est[4]), y_r, self.on_ground
        )
        if self.on_ground:
            self.attitude.hold_heading(yaw_of(b.qw, b.qx, b.qy, b.qz))
        self.attitude.set_target(thrust, self._yaw_rate_rad_s)

    def measure_imu(self) -> None:
        """Sample the IMU now, at the state the last step ended in (for an external autopilot
        that drives ``rotors.command_n`` itself and reads the IMU after every step)."""
        self._measure_imu()

    def _measure_imu(self) -> None:
        """IMU sample of the current acceleration plus the mean of the touchdown impulses since
        the last sample (the floor stopping the body is a force the accelerometer feels; without
        it an integrated IMU gained the impact speed at every bounce)."""
        t, dv = self.t_s, self._impact_dv
        span = t - self._imu_t_s
        ax, ay, az = self._acceleration()
        if span > 0.0 and any(dv):
            ax, ay, az = ax + dv[0] / span, ay + dv[1] / span, az + dv[2] / span
        dv[:] = [0.0, 0.0, 0.0]
        self._imu_t_s = t
        self._imu.measure(t, self.body, ax, ay, az)

    # -- snapshots ------------------------------------------------------------------------------

    @property
    def truth(self) -> VehicleState:
        b = self.body
        return VehicleState(
            t_s=self.t_s,
            pos_m=vec(b.px, b.py, b.pz),
            vel_m_s=vec(b.vx, b.vy, b.vz),
            q_body_to_world=vec(b.qw, b.qx, b.qy, b.qz),
            rates_body_rad_s=vec(b.wx, b.wy, b.wz),
            motor_thrust_n=np.array(self.rotors.thrust_n, dtype=np.float64),
        )

    @property
    def imu(self) -> ImuSample:
        return self._imu.sample()

    @property
    def estimate(self) -> AutopilotEstimate:
        b = self.body
        e = self._est
        return AutopilotEstimate(
            t_s=self._est_t_s,
            pos_m=vec(e[0], e[1], e[2]),
            vel_m_s=vec(e[3], e[4], e[5]),
            q_body_to_world=vec(b.qw, b.qx, b.qy, b.qz),
            yaw_rad=yaw_of(b.qw, b.qx, b.qy, b.qz),
        )

    @property
    def ground_effect_ratios(self) -> tuple[float, ...]:
        """Per-rotor T_IGE/T_OGE applied over the last physics step."""
        return tuple(self._ratios)

    @property
    def thrust_over_weight(self) -> float:
        """Thrust the rotors produce now, ground effect included, over the weight [-]."""
        return self._thrust_n() / (self._mass_kg * self._g)

    def _thrust_n(self) -> float:
        """Total rotor thrust [N] now, each rotor scaled by its ground-effect ratio."""
        return sum(t * g for t, g in zip(self.rotors.thrust_n, self._ratios, strict=True))


class VehicleEffects:
    """The ``settings.effects`` plugins the 6-DOF vehicle applies, grouped by family."""

    def __init__(
        self,
        choices: Sequence[Any],
        geometry: RotorGeometry,
        ceiling_m: float | None,
        hover_thrust_n: float,
    ) -> None:
        self.drag: list[Any] = []
        self.ceiling: list[Any] = []
        self.drift: list[Any] = []
        self.actuator_lag: list[Any] = []
        self.latency: list[Any] = []
        groups = {
            "drag": self.drag,
            "ceiling_effect": self.ceiling,
            "thrust_scale_drift": self.drift,
            "actuator_lag": self.actuator_lag,
            "latency": self.latency,
        }
        for i, choice in enumerate(choices):
            takes = takes_keyword(EFFECTS[choice.name], "hover_thrust_n")  # e.g. a slew limit
            extra = {"hover_thrust_n": hover_thrust_n} if takes else {}
            effect = EFFECTS.create(choice.name, geometry=geometry, **extra, **choice.params)
            family = getattr(effect, "family", None)
            if family not in groups:
                raise ValueError(
                    f"effects[{i}]: {choice.name!r} (family {family!r}) is not simulated by the "
                    f"vehicle; it takes: {', '.join(groups)} (altimeter models go in "
                    "altimeter.fault)"
                )
            if family == "ceiling_effect" and ceiling_m is None:
                raise ValueError(f"effects[{i}]: {choice.name!r} needs world.ceiling_m")
            groups[family].append(effect)
        for lag in self.actuator_lag:
            lag.reset([0.0, 0.0, 0.0, 0.0])
        for line in self.latency:
            line.reset()
        self.ceiling_m = ceiling_m
        self.scales_thrust = bool(self.ceiling or self.drift)

    def force_n(self, vx: float, vy: float, vz: float) -> tuple[float, float, float]:
        """Sum of the drag forces [N] (world) at world velocity (vx, vy, vz) [m/s]."""
        fx = fy = fz = 0.0
        for d in self.drag:
            f = d.force_n((vx, vy, vz))
            fx, fy, fz = fx + float(f[0]), fy + float(f[1]), fz + float(f[2])
        return fx, fy, fz

    def scale_thrust(
        self, ratios: list[float], t_s: float, hub_z_m: list[float], airspeed_m_s: float
    ) -> None:
        """Multiply each rotor's thrust ratio by the ceiling effect and thrust drift, in place."""
        if self.ceiling and self.ceiling_m is not None:
            clearance = [self.ceiling_m - z for z in hub_z_m]
            for c in self.ceiling:
                for i, r in enumerate(c.thrust_ratio(clearance, airspeed_m_s).tolist()):
                    ratios[i] *= r
        for d in self.drift:
            s = float(d.scale(t_s))
            for i in range(len(ratios)):
                ratios[i] *= s

    def start_commands_at(self, command_n: list[float]) -> None:
        """The lagged rotor commands start at ``command_n`` [N] (a vehicle placed in hover)."""
        for lag in self.actuator_lag:
            lag.reset(list(command_n))

    def lag_commands(self, command_n: list[float], dt_s: float) -> None:
        """Replace the rotor commands [N] by their lagged values, in place."""
        for lag in self.actuator_lag:
            command_n[:] = lag.step(command_n, dt_s).tolist()

    def delay(self, t_s: float, value: float) -> float:
        """The altimeter reading visible at ``t_s`` through every latency line."""
        for line in self.latency:
            value = line.step(t_s, value)
        return value


def make_vehicle(settings: Any, seed: int) -> SimVehicle | ReducedZVehicle:
    """The vehicle named by ``settings.vehicle.dynamics``: :class:`SimVehicle` (rigid_body) or
    the thesis's reduced z-axis model (reduced_z, :mod:`sitl.reduced_z`), the latter starting
    at rest at ``settings.scenario.start_altitude_m``."""
    if settings.vehicle.dynamics == "rigid_body":
        return SimVehicle.from_settings(settings, seed)
    v, inner = settings.vehicle, settings.inner_loop
    geometry = v.geometry
    fault = ALTIMETER_FAULTS.create(
        settings.altimeter.fault.name, **settings.altimeter.fault.params
    )
    return ReducedZVehicle(
        altimeter=Altimeter(
            settings.altimeter, fault, v.rotor_radius_m, np.random.default_rng(seed)
        ),
        inner=VerticalVelocityPI(kp=inner.kp_vz, ki=inner.ki_vz, max_vz_m_s=inner.max_vz_m_s),
        ground_effect=GROUND_EFFECTS.create(
            settings.ground_effect.name, geometry=geometry, **settings.ground_effect.params
        ),
        z0_m=settings.scenario.start_altitude_m,
        mass_kg=v.mass_kg,
        gravity_m_s2=v.gravity_m_s2,
        max_thrust_n=v.max_thrust_n,
        inner_period_s=1.0 / inner.rate_hz,
        physics_dt_s=settings.clock.physics_dt_s,
    )
