"""Altimeter fault detectors (thesis eq. 5.18-5.20 and a Kalman-filter variant)."""

from plugins.base import Detector
from plugins.registry import Registry

DETECTORS: Registry[Detector] = Registry(
    "detector", "plugins.detectors.builtin", "gebridge.detectors"
)
