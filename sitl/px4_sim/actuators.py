"""HIL_ACTUATOR_CONTROLS from PX4 -> thrust fractions of the project's rotors.

``SimulatorMavlink::actuator_controls_from_outputs``: ``controls[i]`` is output i of
``actuator_outputs_sim`` (``pwm_out_sim``: a motor scaled to [0, 1], zero when disarmed),
``mode`` has MAV_MODE_FLAG_SAFETY_ARMED (128) when armed, ``flags`` bit 0 = lock-step.
Outputs 1..4 are motors 1..4 of airframe 10016 (:mod:`sitl.firmware.quad_x` maps them).

Motor + propeller: ``T / T_max = f u^2 + (1 - f) u`` for a control ``u`` in [0, 1], PX4's own
thrust model (THR_MDL_FAC = f, ``src/lib/mixer_module/motor_params.yaml``), which the control
allocator inverts; so with the same f in the firmware (default 0: linear) its thrust command
is the physics' thrust, and MPC_THR_HOVER = weight / (4 T_max).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import common as mav

from sitl.firmware.quad_x import rotor_order

LOCKSTEP_FLAG = 1


@dataclass(frozen=True, slots=True)
class ActuatorControls:
    """One decoded HIL_ACTUATOR_CONTROLS: PX4's time [us], armed and lock-step flags and each
    project rotor's thrust as a fraction of its maximum."""

    time_usec: int
    armed: bool
    lockstep: bool
    fractions: tuple[float, float, float, float]


def thrust_fraction(u: float, thr_mdl_fac: float = 0.0) -> float:
    """Thrust fraction of the maximum for a motor control ``u`` (clipped to [0, 1])."""
    u = min(max(float(u), 0.0), 1.0)
    return thr_mdl_fac * u * u + (1.0 - thr_mdl_fac) * u


def decode_controls(msg: Any, thr_mdl_fac: float = 0.0) -> ActuatorControls:
    """A HIL_ACTUATOR_CONTROLS message -> :class:`ActuatorControls` (NaN controls count as 0;
    disarmed gives zero thrust whatever the controls say)."""
    armed = bool(msg.mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
    controls = [c if c == c else 0.0 for c in msg.controls[:4]]  # NaN != NaN
    fractions = rotor_order([thrust_fraction(u, thr_mdl_fac) if armed else 0.0 for u in controls])
    return ActuatorControls(
        int(msg.time_usec),
        armed,
        bool(msg.flags & LOCKSTEP_FLAG),
        tuple(fractions),  # type: ignore[arg-type]
    )
