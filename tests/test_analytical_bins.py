"""`bin_profile`: bin averages of scattered samples, checked against a plain loop.

The reference is a per-bin Python loop (the "naive twin"); averages of the same
numbers, so rtol 1e-13 (summation order only). A linear field averaged over samples
spread uniformly in a bin gives the field at the bin's mean coordinate exactly.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from coupler_cli.analytical import bin_profile


def naive_bin(coord, values, edges):
    n = len(edges) - 1
    means = np.full((n,) + values.shape[1:], np.nan)
    counts = np.zeros(n, dtype=np.int64)
    for k in range(n):
        last = k == n - 1
        sel = (coord >= edges[k]) & ((coord <= edges[k + 1]) if last else (coord < edges[k + 1]))
        counts[k] = sel.sum()
        if counts[k]:
            means[k] = values[sel].mean(axis=0)
    return means, counts


def test_matches_naive_loop_1d_and_2d():
    rng = np.random.default_rng(7)
    coord = rng.uniform(-0.05, 0.55, 5000)  # some samples outside the edges
    values = np.column_stack([np.sin(coord * 9), coord**2])
    edges = np.linspace(0.0, 0.5, 11)
    centers, means, counts = bin_profile(coord, values, edges)
    ref_means, ref_counts = naive_bin(coord, values, edges)
    assert_array_equal(counts, ref_counts)
    assert_allclose(means, ref_means, rtol=1e-13)
    assert_allclose(centers, 0.5 * (edges[1:] + edges[:-1]), rtol=1e-15)
    _, means_1d, _ = bin_profile(coord, values[:, 0], edges)
    assert_allclose(means_1d, ref_means[:, 0], rtol=1e-13)
    assert counts.sum() == np.count_nonzero((coord >= 0.0) & (coord <= 0.5))


def test_edges_inclusive_last_bin_and_empty_bins():
    coord = np.array([0.0, 0.1, 0.2, 0.5, 0.5, 0.7])
    values = np.array([1.0, 2.0, 3.0, 4.0, 6.0, 100.0])
    centers, means, counts = bin_profile(coord, values, [0.0, 0.1, 0.3, 0.4, 0.5])
    assert_array_equal(counts, [1, 2, 0, 2])
    assert_allclose(means[[0, 1, 3]], [1.0, 2.5, 5.0], rtol=1e-15)
    assert np.isnan(means[2])


def test_linear_field_exact():
    rng = np.random.default_rng(3)
    coord = rng.uniform(0.1, 0.725, 2000)
    values = 3.0 - 2.0 * coord
    edges = np.linspace(0.1, 0.725, 6)
    _, means, counts = bin_profile(coord, values, edges)
    sums = np.array(
        [
            coord[(coord >= a) & (coord < b)].mean()
            for a, b in zip(edges[:-1], edges[1:], strict=True)
        ]
    )
    assert_allclose(means, 3.0 - 2.0 * sums, rtol=1e-12)
    assert counts.sum() == coord.size


@pytest.mark.parametrize("edges", [[0.0], [0.0, 0.0, 1.0], [1.0, 0.0]])
def test_bad_edges_rejected(edges):
    with pytest.raises(ValueError):
        bin_profile([0.1], [1.0], edges)


def test_shape_mismatch_rejected():
    with pytest.raises(ValueError):
        bin_profile([0.1, 0.2], [1.0], [0.0, 1.0])
