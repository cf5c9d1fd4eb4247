"""Altimeter fault models delta(t) (thesis 5.2.3), one module each."""

from plugins.base import AltimeterFault
from plugins.registry import Registry

ALTIMETER_FAULTS: Registry[AltimeterFault] = Registry(
    "altimeter fault model", "plugins.faults.builtin", "gebridge.altimeter_faults"
)
