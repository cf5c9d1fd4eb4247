"""Height map of the simulated room: floor, boxes (tables) and ceiling."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from core.vehicle_settings import BoxSettings, WorldSettings
from sitl.world import World


def box(x0: float, x1: float, y0: float, y1: float, h: float) -> BoxSettings:
    return BoxSettings(x_min_m=x0, x_max_m=x1, y_min_m=y0, y_max_m=y1, height_m=h)


def test_floor_only() -> None:
    w = World(WorldSettings())
    assert w.surface_m(3.0, -7.0) == 0.0
    assert not w.has_boxes


def test_table_top_and_floor_around_it() -> None:
    w = World(WorldSettings(boxes=[box(1.0, 2.0, -0.5, 0.5, 0.7)]))
    assert w.surface_m(1.5, 0.0) == 0.7
    assert w.surface_m(0.99, 0.0) == 0.0
    assert w.surface_m(1.5, 0.51) == 0.0
    assert w.surface_m(2.0, 0.5) == 0.7  # the edge belongs to the table


def test_highest_of_overlapping_boxes_wins() -> None:
    w = World(WorldSettings(boxes=[box(0, 2, 0, 2, 0.4), box(1, 3, 1, 3, 0.9)]))
    assert w.surface_m(0.5, 0.5) == 0.4
    assert w.surface_m(1.5, 1.5) == 0.9
    assert w.surface_m(2.5, 2.5) == 0.9


def test_ceiling_must_clear_the_boxes() -> None:
    assert World(WorldSettings(ceiling_m=2.5)).ceiling_m == 2.5
    with pytest.raises(ValueError, match="ceiling_m"):
        World(WorldSettings(boxes=[box(0, 1, 0, 1, 1.0)], ceiling_m=0.8))


def test_box_with_inverted_extent_is_rejected() -> None:
    with pytest.raises(ValidationError, match="x_max_m"):
        box(2.0, 1.0, 0.0, 1.0, 0.5)
