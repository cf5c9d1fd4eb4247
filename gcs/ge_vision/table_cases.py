"""The table of the ``table-pass`` scenario (thesis 5.3 and 6.3) and its two cases: flight height,
table top below the vehicle, forward speed. World frame z up, metres, m/s."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Table:
    """Axis-aligned table [m]: footprint x0..x1, y0..y1, top at height_m above the floor."""

    x0_m: float = 0.4
    x1_m: float = 1.0
    y0_m: float = -0.6
    y1_m: float = 0.6
    height_m: float = 0.4

    def as_box(self) -> dict[str, float]:
        return {
            "x_min_m": self.x0_m,
            "x_max_m": self.x1_m,
            "y_min_m": self.y0_m,
            "y_max_m": self.y1_m,
            "height_m": self.height_m,
        }


@dataclass(frozen=True, slots=True)
class TablePassCase:
    """Flight height above the floor, table top below the vehicle, forward speed, table
    length along x and its near edge ``table_x0_m`` ahead of the start; ``range_weight`` of the
    altimeter's range sensor (1: the 6.3 statement). All in metres and m/s."""

    height_m: float = 0.7
    gap_m: float = 0.3
    speed_m_s: float = 0.15
    table_length_m: float = 1.5
    range_weight: float = 1.0
    vision_noise_m: float = 0.005
    table_x0_m: float = 0.4

    def __post_init__(self) -> None:
        if not 0.05 <= self.gap_m < self.height_m:
            raise ValueError(f"need 0.05 <= gap_m < height_m, got {self.gap_m}, {self.height_m}")
        if not 0.0 < self.speed_m_s <= 1.0:
            raise ValueError(f"speed_m_s must be in (0, 1], got {self.speed_m_s}")

    @property
    def table(self) -> Table:
        x0 = self.table_x0_m
        return Table(x0, x0 + self.table_length_m, -0.6, 0.6, self.height_m - self.gap_m)


CASE_5_3 = TablePassCase()
CASE_6_3 = TablePassCase(height_m=1.5, gap_m=0.5, speed_m_s=0.15)
"""Thesis 6.3: a 1 m table under a 1.5 m flight."""
CASES = {"5.3": CASE_5_3, "6.3": CASE_6_3}
