"""Settings of the tests' ``gcs fly`` flights on the built-in SITL: sped up and paced.

Paced (``clock.gcs_latency_s``, docs/busy-machine-tests.md): the SITL waits for the ground
station's answer to each camera frame, so a loaded machine slows the simulation down instead of
starving the vision loop or lengthening the latency the law sees; the speed factor is then a
ceiling, not a promise. No rerun recording; a 30 s heartbeat wait covers the SITL's start-up on
a loaded 2-core machine.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from core.settings import Settings, load_settings

SPEED = 3.0
"""Simulation seconds per wall second at most."""
GCS_LATENCY_S = 0.015
"""The ground station's answer time the SITL waits for [s of simulation time]: the quiet
machine's median frame-to-setpoint latency is ~10 ms."""


def flight_overrides(overrides: Mapping[str, Any] | None = None, speed: float = SPEED) -> dict:
    """Dotted overrides of a paced test flight at ``speed``, then ``overrides``."""
    return {
        "clock.speed_factor": speed,
        "clock.gcs_latency_s": GCS_LATENCY_S,
        "rerun.mode": "off",
        "link.heartbeat_timeout_s": 30.0,
        **(overrides or {}),
    }


def flight_settings(overrides: Mapping[str, Any] | None = None, speed: float = SPEED) -> Settings:
    """The embedded configuration with :func:`flight_overrides`."""
    return load_settings(overrides=flight_overrides(overrides, speed))
