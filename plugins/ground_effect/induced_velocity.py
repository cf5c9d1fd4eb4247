"""Momentum-theory induced velocities used by the speed-dependent ground-effect models."""

from __future__ import annotations

import math

from plugins.ground_effect.heights import positive

AIR_DENSITY_KG_M3 = 1.225
"""ISA sea-level air density."""

BEBOP_HOVER_THRUST_N = 0.5 * 9.81 / 4.0
"""Hover thrust per rotor of the 0.5 kg Bebop 2 (m g / 4 = 1.226 N); RotorGeometry carries
no mass, so the speed-dependent models take this as their default hover thrust."""


def hover_induced_velocity(thrust_n: float, rotor_radius_m: float, rho_kg_m3: float) -> float:
    """Ideal hover induced velocity v_h = sqrt(T / (2 rho A)) [m/s], A = pi r^2."""
    area_m2 = math.pi * positive("rotor_radius_m", rotor_radius_m) ** 2
    return math.sqrt(positive("thrust_n", thrust_n) / (2.0 * positive("rho", rho_kg_m3) * area_m2))


def forward_induced_velocity(v_h_m_s: float, airspeed_m_s: float) -> float:
    """Glauert induced velocity in level flight (disk angle ~ 0) [m/s].

    Solves v_i = v_h^2 / sqrt(V^2 + v_i^2): v_i^2 = (sqrt(V^4 + 4 v_h^4) - V^2) / 2,
    written in a cancellation-free form; v_i = v_h at V = 0 and ~ v_h^2 / V at high speed.
    """
    v2 = airspeed_m_s * airspeed_m_s
    vh2 = v_h_m_s * v_h_m_s
    return math.sqrt(2.0 * vh2 * vh2 / (math.sqrt(v2 * v2 + 4.0 * vh2 * vh2) + v2))
