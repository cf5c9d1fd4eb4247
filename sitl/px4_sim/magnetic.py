"""The earth's magnetic field at the home point, as the simulated magnetometer measures it.

PX4 checks the magnetometer against its own World Magnetic Model table (declination,
inclination, strength; ``src/lib/world_magnetic_model/geo_magnetic_tables.hpp``, bilinear on a
10 deg grid) and EKF2 takes the declination from it, so the simulated field must be PX4's
field at the home point. :data:`DEFAULT_HOME_FIELD` is that table interpolated as
``geo_mag_declination.cpp`` does at the embedded config's home (47.397742 N, 8.545594 E): 3.41
deg east, 63.16 deg down, 0.4824 gauss. Another home needs its own values (``--mag``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class EarthField:
    """Declination [deg, east of north], inclination [deg, down] and strength [gauss]."""

    declination_deg: float
    inclination_deg: float
    strength_gauss: float

    def ned_gauss(self) -> tuple[float, float, float]:
        """The field vector [gauss] in local NED."""
        d, i = math.radians(self.declination_deg), math.radians(self.inclination_deg)
        horizontal = self.strength_gauss * math.cos(i)
        return horizontal * math.cos(d), horizontal * math.sin(d), self.strength_gauss * math.sin(i)


DEFAULT_HOME_FIELD = EarthField(3.41, 63.16, 0.4824)


def parse_field(text: str) -> EarthField:
    """``DECL,INCL,GAUSS`` -> EarthField; ValueError saying what is wrong."""
    parts = text.split(",")
    try:
        decl, incl, gauss = (float(p) for p in parts)
    except ValueError:
        raise ValueError(f"--mag {text!r}: want DECL_DEG,INCL_DEG,GAUSS (three numbers)") from None
    if not (-180.0 <= decl <= 180.0 and -90.0 <= incl <= 90.0 and 0.0 < gauss < 1.0):
        raise ValueError(f"--mag {text!r}: declination, inclination or strength out of range")
    return EarthField(decl, incl, gauss)
