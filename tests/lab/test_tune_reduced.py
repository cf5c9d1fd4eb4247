"""The reduced model (4.1) of thesis 4.1: its cost at the Table 4.3 gains, the adjoint gradient
(4.5)-(4.6) against finite differences, and a short conjugate-gradient run."""

from __future__ import annotations

import numpy as np
import pytest

from lab.campaign.executors import SerialExecutor
from lab.tune.optimize import Counter, fd_gradient, polak_ribiere
from lab.tune.problems import ReducedObjective
from lab.tune.reduced_model import (
    THESIS_TABLE_4_3,
    PDTuning,
    ReducedModel,
    adjoint_gradient,
    cost,
    jacobians,
    rhs,
    simulate,
)
from lab.tune.signals import ShapedNoise


@pytest.mark.parametrize("column", sorted(THESIS_TABLE_4_3))
def test_table_4_3_gains_give_the_thesis_cost(column):
    """The model and cost reproduce the thesis's J(u*) of its own gains to 4 decimals."""
    row = THESIS_TABLE_4_3[column]
    assert cost(PDTuning(), row["gains"]) == pytest.approx(row["J"], abs=1e-4)


def test_steady_height_is_the_pd_offset_of_the_thesis():
    """No gravity feed-forward: z settles at z_ref - m g / kp1 (thesis: 0.80 and 0.74)."""
    for column, z_thesis in (("approximated", 0.80), ("analytic", 0.74)):
        gains = THESIS_TABLE_4_3[column]["gains"]
        z_end = simulate(PDTuning(), gains)[-1, 0]
        assert z_end == pytest.approx(1.0 - 9.81 / gains[0], abs=2e-3)
        assert z_end == pytest.approx(z_thesis, abs=0.005)


def test_jacobians_match_finite_differences():
    rng = np.random.default_rng(3)
    x, k = rng.normal(size=9), tuple(rng.uniform(0.5, 20.0, 8))
    refs, mdl = (1.0, 0.1, -0.1, 0.5), ReducedModel(iy=0.09, iz=0.11)

    def f(xx, kk):
        pen = 1e-5 * float(np.sum(np.square(kk)))
        return np.array(rhs(tuple(xx), tuple(kk), 1.0, refs, (0, 0, 0), (0, 0, 0, 0), pen, mdl))

    fx, fk = jacobians(x, k, 1.0, refs, 1e-5, mdl)
    e = 1e-6
    fx_num = np.array([(f(x + e * d, k) - f(x - e * d, k)) / (2 * e) for d in np.eye(9)]).T
    kk = np.asarray(k)
    fk_num = np.array([(f(x, kk + e * d) - f(x, kk - e * d)) / (2 * e) for d in np.eye(8)]).T
    np.testing.assert_allclose(fx, fx_num, atol=1e-6)
    np.testing.assert_allclose(fk, fk_num, atol=1e-6)


@pytest.mark.parametrize("gains", [(1.5,) * 8, THESIS_TABLE_4_3["analytic"]["gains"]])
def test_adjoint_gradient_matches_central_differences(gains):
    prob = PDTuning()
    j, grad = adjoint_gradient(prob, gains)
    assert j == cost(prob, gains)
    h = 1e-5
    num = np.array([(cost(prob, np.add(gains, h * d)) - cost(prob, np.subtract(gains, h * d)))
                    / (2 * h) for d in np.eye(8)])  # fmt: skip
    assert np.max(np.abs(grad - num)) <= 1e-3 * np.max(np.abs(num))


def test_adjoint_gradient_with_stochastic_test_signals():
    """Held test signals (4.3.1) on z_ref and the body rates: the co-state still matches."""
    prob0 = PDTuning(duration_s=2.0)
    n = prob0.n_steps
    r1, r2 = np.random.default_rng(5).spawn(2)
    z = ShapedNoise(2, 5.5, 5.0).sample(r1, n, prob0.dt_s)
    rates = np.stack([ShapedNoise(1, 1.0, 5.0).sample(r, n, prob0.dt_s) for r in r2.spawn(3)], 1)
    prob = PDTuning(duration_s=2.0, z_ref_signal=z, rate_disturbance=rates)
    gains = np.full(8, 3.0)
    assert cost(prob, gains) != cost(prob0, gains)
    _, grad = adjoint_gradient(prob, gains)
    h = 1e-5
    num = np.array([(cost(prob, gains + h * d) - cost(prob, gains - h * d)) / (2 * h)
                    for d in np.eye(8)])  # fmt: skip
    assert np.max(np.abs(grad - num)) <= 2e-3 * np.max(np.abs(num))


def test_conjugate_gradient_passes_the_thesis_cost_in_a_few_iterations():
    """From gains 1.5 (J = 185) PR-CG with the difference gradient (4.7) gets below the
    thesis's J(u*) = 0.8450 within 12 iterations; each gradient costs n = 8 new simulations."""
    obj = Counter(ReducedObjective(PDTuning(), SerialExecutor()))
    res = polak_ribiere(obj, [1.5] * 8, fd_gradient(obj, 1e-6), max_iter=12)
    assert res.history[0][1] == pytest.approx(185.4, abs=0.1)
    assert res.fun < THESIS_TABLE_4_3["approximated"]["J"]
    assert all(b[1] <= a[1] for a, b in zip(res.history, res.history[1:], strict=False))
    assert res.points == obj.points > 8 * 12


def test_bad_gain_vector_and_signal_shapes_are_rejected():
    with pytest.raises(ValueError, match="need 8 gains"):
        cost(PDTuning(), [1.0] * 7)
    with pytest.raises(ValueError, match="rate_disturbance must have shape"):
        PDTuning(rate_disturbance=np.zeros((10, 3)))
