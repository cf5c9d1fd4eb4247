"""The 6-DOF SITL vehicle behind the lock-step runner's vehicle interface: the in-process twin
of ``gcs fly`` (same rigid body, rotors, inner loops and altimeter as the MAVLink SITL; vision
is the true altitude with the scenario's noise, rate and latency instead of SLAM).

``fly_twin(spec)`` gives the mission timing of ``gcs fly``: take-off from the floor on the
autopilot's own altimeter, the outer loop from ``TAKEOFF_S``, ``settle_s`` at the start
altitude, the step to the low reference, ``hold_s`` there; RMSE from ``rmse_after_step_s``
after the step (the fly mission's :class:`~gcs.app.mission.FlightPlan` defaults).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from core.settings import Settings, load_settings
from gcs.app.flight_data import FlightPlan  # the fly mission's plan is the one source of timing
from gcs.scenarios import Scenario
from sitl.altimeter import Altimeter
from sitl.vehicle import SimVehicle

TAKEOFF_S = 4.0
"""Outer loop start [s] of the twin: the take-off (0.5 m/s, gain 1/s) is then within ~3 cm of
1 m and still, as when ``gcs fly`` initialises SLAM and starts the settle phase."""
TAKEOFF_VZ_M_S = 0.5
"""The autopilot's take-off speed [m/s] (``autopilot.takeoff_speed_m_s``, PX4 MPC_TKO_SPEED)."""


def twin_settings(spec: Scenario) -> Settings:
    """The default configuration with the airframe (6-DOF), ground effect, altimeter (and its
    fault), inner loop and physics step of ``spec``; camera off, no other effects."""
    return load_settings(
        overrides={
            "vehicle": spec.airframe.model_dump() | {"dynamics": "rigid_body"},
            "ground_effect.name": spec.ground_effect,
            "ground_effect.params": dict(spec.ground_effect_params),
            "effects": [],
            "altimeter.period_s": spec.altimeter_period_s,
            "altimeter.noise_m": spec.altimeter_noise_m,
            "altimeter.fault": {"name": spec.fault, "params": dict(spec.fault_params)},
            "inner_loop.rate_hz": 1.0 / spec.inner_period_s,
            "inner_loop.kp_vz": spec.kp2,
            "inner_loop.ki_vz": spec.ki2,
            "inner_loop.max_vz_m_s": spec.inner_max_vz_m_s,
            "clock.physics_dt_s": spec.physics_dt_s,
            "camera.enabled": False,
        }
    )


class RigidBodyTwin:
    """:class:`~sitl.vehicle.SimVehicle` with the interface of
    :class:`~sitl.reduced_z.ReducedZVehicle` (``t_s``, ``z_m``, ``vz_m_s``, ``thrust_cmd``,
    ``altimeter``, ``sense()``, ``act(vz_cmd)``).

    The 6-DOF vehicle samples its altimeter inside its own inner-loop tick, at the start of each
    ``act``; so at time t the runner sees readings up to t - inner period, as a MAVLink client
    does. ``z_m`` is the true height of the centre of mass above the floor, ``vz_m_s`` the
    autopilot's vertical speed estimate (inertial, equal to the truth in the SITL). Starts armed
    on the floor; x-y velocity and yaw rate targets are zero.
    """

    def __init__(self, settings: Settings, rng: np.random.Generator) -> None:
        self.sim = SimVehicle(settings, rng)
        self.sim.arm()
        self._steps_per_tick = round(1.0 / (settings.inner_loop.rate_hz * self.sim.dt_s))
        self._max_thrust_n = settings.vehicle.max_thrust_n

    @property
    def altimeter(self) -> Altimeter:
        return self.sim.altimeter

    @property
    def t_s(self) -> float:
        return self.sim.t_s

    @property
    def z_m(self) -> float:
        return float(self.sim.body.pz)

    @property
    def vz_m_s(self) -> float:
        return float(self.sim.estimate.vel_m_s[2])

    @property
    def thrust_cmd(self) -> float:
        """Collective rotor thrust command over the maximum thrust (0-1)."""
        return sum(self.sim.rotors.command_n) / self._max_thrust_n

    def sense(self) -> float:
        """The autopilot's altitude (the altimeter reading of its last inner tick) [m]."""
        return float(self.sim.estimate.pos_m[2])

    def act(self, vz_cmd_m_s: float) -> None:
        """Command vz [m/s] (z up) and advance one inner-loop period."""
        self.sim.set_velocity_target((0.0, 0.0, vz_cmd_m_s))
        self.sim.step(self._steps_per_tick)


def fly_twin(
    spec: Scenario, hold_s: float | None = None, rmse_after_step_s: float | None = None
) -> Scenario:
    """``spec`` on the 6-DOF vehicle with the ``gcs fly`` mission timing (see the module);
    ``hold_s`` and ``rmse_after_step_s`` default to the fly plan's."""
    plan = FlightPlan()
    hold = plan.hold_s if hold_s is None else hold_s
    after = plan.rmse_after_step_s if rmse_after_step_s is None else rmse_after_step_s
    step_at = TAKEOFF_S + plan.settle_s
    return dataclasses.replace(
        spec,
        name=f"{spec.name}/rigid_body",
        airframe=spec.airframe.model_copy(update={"dynamics": "rigid_body"}),
        takeoff_vz_m_s=TAKEOFF_VZ_M_S,
        outer_start_s=TAKEOFF_S,
        step_at_s=step_at,
        duration_s=step_at + hold,
        rmse_from_s=step_at + after,
    )
