"""Ground-effect thrust models: hand-computed values and a registry-wide contract."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plugins.base import RotorGeometry
from plugins.ground_effect import GROUND_EFFECTS
from plugins.ground_effect.induced_velocity import (
    forward_induced_velocity,
    hover_induced_velocity,
)

BEBOP = RotorGeometry(rotor_radius_m=0.0762, arm_length_m=0.12)
R = 0.0762


def ratio(name: str, height_m, airspeed_m_s: float = 0.0, **params) -> np.ndarray:
    return GROUND_EFFECTS.create(name, geometry=BEBOP, **params).thrust_ratio(
        height_m, airspeed_m_s
    )


def test_thesis_eq_5_36_hand_values():
    # R = 4 r = 0.3048 m. z = 0.5 m: R / 4z = 0.1524, squared 0.02322576,
    # 1 / (1 - 0.02322576) = 1 / 0.97677424 = 1.0237780...
    assert ratio("thesis", 0.5) == pytest.approx(1.0 / 0.97677424, rel=1e-9)
    # z = 1 m: (0.3048 / 4)^2 = 0.00580644 -> 1 / 0.99419356 = 1.0058404...
    assert ratio("thesis", 1.0) == pytest.approx(1.0 / 0.99419356, rel=1e-9)
    # below z = 0.5 R = 0.1524 m the height is clamped: (1 / 2)^2 = 1/4 -> 4/3
    assert np.allclose(ratio("thesis", [0.0, 0.1, 0.1524]), 4.0 / 3.0)


def test_cheeseman_bennett_eq_3_2_hand_values():
    # z = R: (1/4)^2 = 1/16 -> 16/15; z = 2R: 1/64 -> 64/63
    assert np.allclose(ratio("cheeseman_bennett", [R, 2 * R]), [16 / 15, 64 / 63], rtol=1e-12)
    # radius_scale 2 at z = 2R behaves like scale 1 at z = R
    assert ratio("cheeseman_bennett", 2 * R, radius_scale=2.0) == pytest.approx(16 / 15)


def test_hover_induced_velocity_bebop():
    # T = 0.5 * 9.81 / 4 = 1.22625 N, A = pi 0.0762^2 = 0.0182415 m^2,
    # v_h = sqrt(1.22625 / (2 * 1.225 * 0.0182415)) = sqrt(27.438) = 5.2381 m/s
    v_h = hover_induced_velocity(1.22625, R, 1.225)
    assert v_h == pytest.approx(5.2381, abs=1e-3)
    # Glauert at V = v_h: v_i^2 = v_h^2 (sqrt 5 - 1) / 2
    assert forward_induced_velocity(v_h, v_h) == pytest.approx(
        v_h * math.sqrt((math.sqrt(5.0) - 1.0) / 2.0), rel=1e-12
    )
    assert forward_induced_velocity(v_h, 0.0) == pytest.approx(v_h, rel=1e-12)


def test_cheeseman_bennett_forward_eq_3_4_hand_values():
    v_h = hover_induced_velocity(0.5 * 9.81 / 4.0, R, 1.225)
    # hover: eq. (3.2)
    assert ratio("cheeseman_bennett_forward", R) == pytest.approx(16 / 15)
    # V = v_h: (mu/lambda)^2 = V^2 / v_i^2 = 2 / (sqrt 5 - 1) = 1.618034 (golden ratio),
    # 1 / (1 - (1/16) / 2.618034) = 1 / (1 - 0.0238729) = 1.0244568
    assert ratio("cheeseman_bennett_forward", R, v_h) == pytest.approx(1.0244568, rel=1e-6)


def test_hayden_eq_3_3_hand_values():
    # z = 2R: (2R/z)^2 = 1, 1 + 0.0379 / 0.9926 = 1.0381825, ^(2/3) = 1.025295
    assert ratio("hayden", 2 * R) == pytest.approx(1.025295, rel=1e-6)
    # z = R: 1 + 4 * 0.0379 / 0.9926 = 1.1527302, ^(2/3) = 1.099390
    assert ratio("hayden", R) == pytest.approx(1.099390, rel=1e-6)


def test_exponential_eq_3_7_hand_values():
    # c_a = 0.5, c_b = 2, z = R: 1 + 0.5 e^-2 = 1 + 0.5 * 0.1353353 = 1.0676676
    assert ratio("exponential", R, c_a=0.5, c_b=2.0) == pytest.approx(1.0676676, rel=1e-6)
    # finite at the ground: 1 + c_a; negative heights clamp to 0
    assert np.allclose(ratio("exponential", [0.0, -1.0], c_a=0.5, c_b=2.0), 1.5)
    # the defaults match eq. (3.2) at z/R = 1 and 2 (to the 4 digits of c_b = 1.435)
    assert np.allclose(ratio("exponential", [R, 2 * R]), [16 / 15, 64 / 63], rtol=1e-4)


def test_sanchez_cuevas_eq_3_13_hand_values():
    # z = R = 0.0762, d = 0.24 sin 45 deg = 0.1697056, b = 0.24, k_b = 2:
    #   (R/4z)^2                         = 0.0625
    #   R^2 z / (d^2 + 4z^2)^1.5         = 4.42450e-4 / 0.05202576^1.5 = 0.0372851
    #   R^2/2 z / (2d^2 + 4z^2)^1.5      = 2.21225e-4 / 0.08082576^1.5 = 0.0096271
    #   2 R^2 z / (b^2 + 4z^2)^1.5 k_b   = 8.84900e-4 / 0.08082576^1.5 * 2 = 0.0770169
    # 1 / (1 - 0.0625 - 0.0372851 - 0.0096271 - 0.0770169) = 1 / 0.8135709 = 1.229150
    assert ratio("sanchez_cuevas", R) == pytest.approx(1.229150, rel=1e-5)
    # k_b = 0 drops the body-lift term: 1 / (1 - 0.0625 - 0.0372851 - 0.0096271)
    #   = 1 / 0.8905878 = 1.122855
    assert ratio("sanchez_cuevas", R, k_b=0.0) == pytest.approx(1.122855, rel=1e-5)


def test_kan_eq_3_15a_hand_values():
    v_h = hover_induced_velocity(0.5 * 9.81 / 4.0, R, 1.225)
    # hover, z = R: T/T_h = 1 - 3/25 = 0.88 -> 1 / 0.88 = 1.1363636
    assert ratio("kan", R) == pytest.approx(1.0 / 0.88)
    # V = v_h: 1 - 0.12 / 1.06 = 0.8867925 -> 1.1276596
    assert ratio("kan", R, v_h) == pytest.approx(1.0 / (1.0 - 0.12 / 1.06))


def test_none_is_one():
    assert np.array_equal(ratio("none", [[0.0, 1.0], [2.0, 3.0]]), np.ones((2, 2)))


HEIGHTS_M = np.linspace(0.0, 10.0, 2001)


@pytest.mark.parametrize("name", GROUND_EFFECTS.names())
def test_ground_effect_contract(name):
    model = GROUND_EFFECTS.create(name, geometry=BEBOP)
    r = model.thrust_ratio(HEIGHTS_M)
    assert r.shape == HEIGHTS_M.shape
    assert np.all(np.isfinite(r))
    assert np.all(r >= 1.0)
    assert abs(r[-1] - 1.0) < 0.01
    assert np.all(np.diff(r) <= 0.0), "hover ratio must not grow with height"
    # forward speed never increases the effect; shapes survive any input layout
    assert np.all(model.thrust_ratio(HEIGHTS_M, 3.0) <= r + 1e-12)
    assert model.thrust_ratio(np.full((2, 3), 0.3)).shape == (2, 3)
    with pytest.raises(ValueError, match="NaN"):
        model.thrust_ratio([0.3, float("nan")])


@pytest.mark.parametrize("name", GROUND_EFFECTS.names())
def test_parameters_are_constructor_arguments_within_bounds(name):
    cls = GROUND_EFFECTS[name]
    for pname, spec in cls.parameters.items():
        assert spec.lower <= spec.default <= spec.upper
        for value in (spec.lower, spec.upper):
            r = cls(BEBOP, **{pname: value}).thrust_ratio(HEIGHTS_M)
            assert np.all(np.isfinite(r)), f"{name}.{pname}={value}"
        with pytest.raises(ValueError, match=pname):
            cls(BEBOP, **{pname: spec.upper + 1.0})
    with pytest.raises(ValueError, match="unknown parameter"):
        cls(BEBOP, not_a_parameter=1.0)


def test_bad_geometry_is_a_clear_error():
    with pytest.raises(ValueError, match="rotor_radius_m"):
        GROUND_EFFECTS.create("thesis", geometry=RotorGeometry(0.0, 0.12))
