"""The room the vehicle flies in: a height map (floor at z = 0 plus axis-aligned boxes) and an
optional ceiling. World frame, metres, z up.

Boxes are solid from the floor to their top face (a table is treated as a block): the surface
under a point is the highest top face whose footprint contains it, or the floor.
"""

from __future__ import annotations

from core.vehicle_settings import WorldSettings


class World:
    """Height map and ceiling of the simulated room."""

    def __init__(self, settings: WorldSettings) -> None:
        # Highest boxes first so that the first hit is the surface.
        boxes = sorted(settings.boxes, key=lambda b: b.height_m, reverse=True)
        self._boxes = tuple((b.x_min_m, b.x_max_m, b.y_min_m, b.y_max_m, b.height_m) for b in boxes)
        self.ceiling_m = settings.ceiling_m
        top = max((b.height_m for b in boxes), default=0.0)
        if self.ceiling_m is not None and self.ceiling_m <= top:
            raise ValueError(
                f"world.ceiling_m ({self.ceiling_m} m) must be above the highest box ({top} m)"
            )

    def surface_m(self, x_m: float, y_m: float) -> float:
        """Height of the surface directly below (x, y) [m]; 0 on the floor."""
        for x0, x1, y0, y1, h in self._boxes:
            if x0 <= x_m <= x1 and y0 <= y_m <= y1:
                return h
        return 0.0

    @property
    def has_boxes(self) -> bool:
        return bool(self._boxes)
