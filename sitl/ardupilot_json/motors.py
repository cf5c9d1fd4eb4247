"""ArduCopter quad-X servo outputs -> thrust fractions of the project's rotors.

Motor order and spin: :mod:`sitl.firmware.quad_x` (servo 1..4 = motor 1..4).

ESC and propeller model: ``a = (pwm_norm - spin_min) / (spin_max - spin_min)`` clipped to
[0, 1] with ``pwm_norm = (pwm - pwm_min) / (pwm_max - pwm_min)``, and thrust
``T = T_max ((1 - expo) a + expo a^2)``: the curve ArduCopter's thrust linearisation inverts
(``Thrust_Linearization::apply_thrust_curve_and_volt_scaling``), so with MOT_SPIN_MIN,
MOT_SPIN_MAX, MOT_THST_EXPO and MOT_PWM_MIN/MAX set to these values the firmware's thrust
command is linear in the physics' thrust and MOT_THST_HOVER = weight / (4 T_max).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from sitl.firmware.quad_x import rotor_order


@dataclass(frozen=True, slots=True)
class PwmThrustCurve:
    """ESC range [us], dead band and thrust curve of one motor + propeller."""

    pwm_min_us: float = 1000.0
    pwm_max_us: float = 2000.0
    spin_min: float = 0.15
    spin_max: float = 0.95
    expo: float = 0.65

    def __post_init__(self) -> None:
        if not self.pwm_max_us > self.pwm_min_us:
            raise ValueError("pwm_max_us must exceed pwm_min_us")
        if not 0.0 <= self.spin_min < self.spin_max <= 1.0:
            raise ValueError("need 0 <= spin_min < spin_max <= 1")
        if not 0.0 <= self.expo <= 1.0:
            raise ValueError("expo must be in [0, 1]")

    def thrust_fraction(self, pwm_us: float) -> float:
        """Thrust as a fraction of the maximum for a servo output [us] (0 below spin_min)."""
        norm = (pwm_us - self.pwm_min_us) / (self.pwm_max_us - self.pwm_min_us)
        a = min(max((norm - self.spin_min) / (self.spin_max - self.spin_min), 0.0), 1.0)
        return (1.0 - self.expo) * a + self.expo * a * a


def thrust_fractions(pwm_us: Sequence[int], curve: PwmThrustCurve) -> list[float]:
    """Thrust fraction of each project rotor from the first four servo outputs [us]."""
    if len(pwm_us) < 4:
        raise ValueError(f"a quad needs 4 servo outputs, got {len(pwm_us)}")
    return rotor_order([curve.thrust_fraction(p) for p in pwm_us[:4]])
