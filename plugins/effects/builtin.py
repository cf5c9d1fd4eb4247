"""Imports the built-in plugins so that they register themselves."""

from plugins.effects import (
    actuator_lag,
    altimeter_ge_bias,
    ceiling,
    drag,
    latency,
    motor_slew,
    thrust_drift,
)

__all__ = [
    "actuator_lag",
    "altimeter_ge_bias",
    "ceiling",
    "drag",
    "latency",
    "motor_slew",
    "thrust_drift",
]
