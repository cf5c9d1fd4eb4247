"""The quad X motor order both firmwares use, mapped to the project's rotors.

ArduCopter (``AP_MotorsMatrix::setup_quad_matrix``, MOTOR_FRAME_TYPE_X): servo 1 = motor 1
front-right (CCW), servo 2 = rear-left (CCW), servo 3 = front-left (CW), servo 4 = rear-right
(CW). PX4 airframe 10016 none_iris (``ROMFS/px4fmu_common/init.d-posix/airframes``): CA_ROTOR0
front-right (KM +0.05, CCW), CA_ROTOR1 rear-left (+, CCW), CA_ROTOR2 front-left (-, CW),
CA_ROTOR3 rear-right (-, CW), outputs 1..4 = motors 1..4 (PWM_MAIN_FUNC1..4 = 101..104). The
same order. The project's rotors (:mod:`sitl.rotors`) are front-left (CW), rear-left (CCW),
rear-right (CW), front-right (CCW), so the spin directions agree rotor by rotor.
"""

from __future__ import annotations

from collections.abc import Sequence

ROTOR_OF_MOTOR = (3, 1, 0, 2)
"""Project rotor index driven by firmware motor outputs 1..4 (0-based here)."""


def rotor_order(by_motor: Sequence[float]) -> list[float]:
    """Values given per firmware motor (the first four) in the project's rotor order."""
    if len(by_motor) < 4:
        raise ValueError(f"a quad needs 4 motor outputs, got {len(by_motor)}")
    out = [0.0, 0.0, 0.0, 0.0]
    for motor, rotor in enumerate(ROTOR_OF_MOTOR):
        out[rotor] = float(by_motor[motor])
    return out
