"""Outer-loop laws (thesis 5.1, 5.2.2): PD, FTC 1, FTC 2, multi-controller."""

from plugins.base import OuterLoop
from plugins.registry import Registry

CONTROLLERS: Registry[OuterLoop] = Registry(
    "controller", "plugins.controllers.builtin", "gebridge.controllers"
)
