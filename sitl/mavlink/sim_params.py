"""Parameters of the simulator itself (both personalities): which ground-effect and which
altimeter-fault plugin the vehicle uses, by index into the sorted registry names.

Changing one rebuilds the vehicle (same seed), so it is refused while armed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from plugins.faults import ALTIMETER_FAULTS
from plugins.ground_effect import GROUND_EFFECTS
from sitl.mavlink.params import Param


def _plugin_param(
    name: str,
    choice: Any,
    names: list[str],
    is_armed: Callable[[], bool],
    rebuild: Callable[[], None],
) -> Param:
    def get() -> float:
        return float(names.index(choice.name)) if choice.name in names else -1.0

    def set_(x: float) -> str | None:
        new = names[int(x)]
        if new == choice.name:
            return None
        if is_armed():
            return f"{name}: change it while disarmed"
        choice.name, choice.params = new, {}
        rebuild()
        return None

    listing = ", ".join(f"{i}={n}" for i, n in enumerate(names))
    return Param(name, get, set_, 0, len(names) - 1, integer=True, description=listing)


def simulator_params(
    settings: Any, is_armed: Callable[[], bool], rebuild: Callable[[], None]
) -> list[Param]:
    """SIM_GE_MODEL and SIM_ALT_FAULT over ``settings.ground_effect`` / ``altimeter.fault``."""
    return [
        _plugin_param(
            "SIM_GE_MODEL", settings.ground_effect, GROUND_EFFECTS.names(), is_armed, rebuild
        ),
        _plugin_param(
            "SIM_ALT_FAULT", settings.altimeter.fault, ALTIMETER_FAULTS.names(), is_armed, rebuild
        ),
    ]
