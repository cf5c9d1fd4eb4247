"""Ground-effect thrust models T_IGE/T_OGE (thesis 3.3.2), one module each."""

from plugins.base import GroundEffectModel
from plugins.registry import Registry

GROUND_EFFECTS: Registry[GroundEffectModel] = Registry(
    "ground-effect model", "plugins.ground_effect.builtin", "gebridge.ground_effects"
)
