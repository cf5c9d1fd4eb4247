"""Every swappable model of the project, each registered by name.

Registries (one per kind of part), shared by the SITL and the sim-to-real diagnoser:

- ``GROUND_EFFECTS``  thrust ratio T_IGE/T_OGE per rotor (``plugins.ground_effect``)
- ``ALTIMETER_FAULTS`` additive altimeter fault delta(t) (``plugins.faults``)
- ``EFFECTS``          other effects: drag, lag, latency, ceiling, drift (``plugins.effects``)
- ``CONTROLLERS``      outer-loop laws PD / FTC 1 / FTC 2 / multi (``plugins.controllers``)
- ``DETECTORS``        altimeter fault detectors (``plugins.detectors``)

Third parties add models through the entry-point group named by each registry
(e.g. ``gebridge.ground_effects``) without editing this package.
"""

from plugins.registry import Registry

__all__ = ["Registry"]
