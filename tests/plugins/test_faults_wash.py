"""The GE altimeter faults need rotor wash: they scale with the rotors' thrust over the weight."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from plugins.base import AltimeterContext
from plugins.faults import ALTIMETER_FAULTS

BEBOP_R_M = 0.0762


def deltas(name: str, thrust_over_weight: float, height_m: float = 0.3) -> np.ndarray:
    """delta every 0.05 s for 60 s at a constant height and thrust, seed 4."""
    fault = ALTIMETER_FAULTS.create(name)
    fault.reset(np.random.default_rng(4))
    base = AltimeterContext(0.0, height_m, height_m, 0.0, 0.0, BEBOP_R_M, thrust_over_weight)
    return np.array(
        [fault.delta(dataclasses.replace(base, t_s=float(t))) for t in np.arange(0.0, 60.0, 0.05)]
    )


@pytest.mark.parametrize("name", ["stochastic_ge", "ge_bias"])
def test_ge_fault_is_zero_without_rotor_wash_and_linear_in_the_thrust(name: str) -> None:
    hover = deltas(name, 1.0)
    assert np.abs(hover).max() > 0.02  # the comparison covers a real fault
    assert np.all(deltas(name, 0.0) == 0.0)  # parked, rotors stopped: no pressure fault
    assert np.allclose(deltas(name, 0.4), 0.4 * hover, atol=1e-12)
    assert np.allclose(deltas(name, -0.1), 0.0)  # never negative wash


def test_the_default_context_is_a_hovering_vehicle() -> None:
    ctx = AltimeterContext(0.0, 0.3, 0.3, 0.0, 0.0, BEBOP_R_M)
    assert ctx.thrust_over_weight == 1.0 and ctx.rotor_wash == 1.0


def test_the_table_jump_is_geometric_and_ignores_the_wash() -> None:
    """The range over a table jumps by the table's height whatever the rotors do."""
    parked, flying = (ALTIMETER_FAULTS.create("range_surface_jump") for _ in range(2))
    over_table = AltimeterContext(1.0, 0.8, 0.3, 0.5, 0.0, BEBOP_R_M, 0.0)
    jump = parked.delta(over_table)
    assert jump < -0.1
    assert flying.delta(dataclasses.replace(over_table, thrust_over_weight=1.0)) == jump
