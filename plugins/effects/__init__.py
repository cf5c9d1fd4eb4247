"""Other effects a simulator may miss: drag, actuator lag, latency, ceiling, thrust drift."""

from typing import Any

from plugins.registry import Registry

EFFECTS: Registry[Any] = Registry("effect", "plugins.effects.builtin", "gebridge.effects")
