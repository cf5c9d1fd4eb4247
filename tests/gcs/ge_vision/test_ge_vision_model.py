"""The numpy network of the thesis family: layer arithmetic, shapes, the shipped model."""

import numpy as np
import pytest
from scipy.signal import correlate

from gcs.ge_vision.model import (
    CHOSEN,
    THESIS_FAMILY,
    Arch,
    GeNet,
    conv3x3_relu,
    maxpool2,
    normalise,
)


def test_conv_matches_scipy_cross_correlation():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(2, 7, 6, 3)).astype(np.float32)
    w = rng.normal(size=(3, 3, 3, 4)).astype(np.float32)
    b = rng.normal(size=4).astype(np.float32)
    got = conv3x3_relu(x, w, b)
    for n in range(2):
        for o in range(4):
            ref = sum(correlate(x[n, :, :, c], w[:, :, c, o], mode="valid") for c in range(3))
            np.testing.assert_allclose(got[n, :, :, o], np.maximum(ref + b[o], 0), atol=1e-5)


def test_maxpool_floors_odd_sides():
    x = np.arange(2 * 5 * 5 * 1, dtype=np.float32).reshape(2, 5, 5, 1)
    y = maxpool2(x)
    assert y.shape == (2, 2, 2, 1)
    assert y[0, 0, 0, 0] == x[0, 1, 1, 0] and y[1, 1, 1, 0] == x[1, 3, 3, 0]


def test_normalise_per_sample_and_constant():
    x = np.stack([np.full((100, 100, 2), 3.0), np.linspace(-2, 5, 20000).reshape(100, 100, 2)])
    y = normalise(x)
    assert np.all(y[0] == 0.0)
    assert y[1].min() == 0.0 and y[1].max() == pytest.approx(1.0)


def test_family_is_the_thesis_grid_and_chosen_is_2conv32():
    assert len(THESIS_FAMILY) == 27 and CHOSEN.name == "2-conv-32-nodes-0-dense"
    assert CHOSEN.feature_side() == 23  # 100 -> 98 -> 49 -> 47 -> 23
    with pytest.raises(ValueError):
        Arch(4, 32, 0)


def test_wrong_weight_shape_is_rejected():
    shapes = GeNet.param_shapes(CHOSEN)
    params = {k: np.zeros(s, np.float32) for k, s in shapes.items()}
    params["out_w"] = np.zeros((10, 1), np.float32)
    with pytest.raises(ValueError, match="out_w"):
        GeNet(CHOSEN, params)


def test_shipped_model_loads_and_round_trips(tmp_path):
    net = GeNet.load()
    assert net.arch == CHOSEN
    flow = np.random.default_rng(0).normal(size=(3, 100, 100, 2)).astype(np.float32)
    p = net.probability(flow)
    assert p.shape == (3,) and np.all((p > 0) & (p < 1))
    net.save(tmp_path / "m.npz")
    np.testing.assert_array_equal(GeNet.load(tmp_path / "m.npz").probability(flow), p)
    with pytest.raises(ValueError):
        net.probability(np.zeros((1, 50, 50, 2)))


def test_mirrored_flow_reverses_columns_and_negates_u():
    from lab.ge_vision.train import mirrored

    x = np.random.default_rng(2).normal(size=(2, 100, 100, 2)).astype(np.float32)
    m = mirrored(x)
    assert m[0, 5, 0, 0] == -x[0, 5, 99, 0] and m[1, 7, 3, 1] == x[1, 7, 96, 1]
    np.testing.assert_array_equal(mirrored(m), x)
