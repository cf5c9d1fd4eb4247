"""The moving-block bootstrap of the bin means (the where tables' null spread)."""

from __future__ import annotations

import numpy as np
import pytest

from simgap.where import BOOTSTRAP_REPLICATES, bootstrap_bin_se


def _gathered(noise: np.ndarray, labels: np.ndarray, n_bins: int, block: int, seed: int):  # type: ignore[no-untyped-def]
    """The same bootstrap sample by sample: resampled series, then each bin's mean."""
    rng = np.random.default_rng(seed)
    n = len(noise)
    onehot = np.zeros((n, n_bins))
    ok = labels >= 0
    onehot[np.flatnonzero(ok), labels[ok]] = 1.0
    means = []
    for chunk in range(0, BOOTSTRAP_REPLICATES, 20):
        b = min(20, BOOTSTRAP_REPLICATES - chunk)
        starts = rng.integers(0, n - block + 1, size=(b, -(-n // block)))
        idx = (starts[:, :, None] + np.arange(block)).reshape(b, -1)[:, :n]
        means.append(noise[idx] @ onehot / np.maximum(onehot.sum(axis=0), 1.0))
    return np.std(np.concatenate(means), axis=0, ddof=1)


@pytest.mark.parametrize(
    ("n", "block", "run"), [(3001, 7, 250), (600, 4, 1), (997, 13, 40), (500, 5, 10_000)]
)
def test_block_sums_give_the_sample_by_sample_bootstrap(n: int, block: int, run: int) -> None:
    """Bins in runs of ``run`` samples (1: every block crosses an edge; 10 000: one bin)."""
    rng = np.random.default_rng(n)
    noise = np.convolve(rng.standard_normal(n + 9), np.ones(10) / 10, "valid")
    labels = np.repeat(rng.integers(-1, 4, n // run + 1), run)[:n]
    se = bootstrap_bin_se(noise, labels, 4, block, np.random.default_rng(5))
    np.testing.assert_allclose(se, _gathered(noise, labels, 4, block, 5), rtol=1e-9, atol=1e-15)
    assert np.all(se[np.bincount(labels[labels >= 0], minlength=4) > 0] > 0.0)
