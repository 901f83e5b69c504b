"""Neighbour lists against brute force.

The cell search (half-cutoff cells, contiguous x-runs) must find exactly the pairs
closer than the cutoff, no more, no fewer, for clustered and spread clouds and for
grids coarsened by the cell cap; the sort order must be by cell, and the cross
list (particles to wall ghosts) must match brute force too.
"""
import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from solver.sph import neighbours


def _brute(xt, xs, cutoff, same):
    d2 = ((xt[:, None, :] - xs[None, :, :]) ** 2).sum(axis=2)
    close = d2 < cutoff * cutoff
    if same:
        np.fill_diagonal(close, False)
    return [set(np.flatnonzero(row)) for row in close]


def _rows(start, index):
    return [set(index[start[i]:start[i + 1]]) for i in range(start.size - 1)]


@given(st.integers(2, 250), st.floats(0.05, 3.0), st.integers(0, 2 ** 31 - 1))
def test_list_equals_brute_force(n, cutoff, seed):
    rng = np.random.default_rng(seed)
    # a dense cluster inside a sparse cloud: cells of very different occupancy
    x = np.concatenate([rng.normal(0.0, 0.3, (n // 2, 3)),
                        rng.uniform(-4.0, 4.0, (n - n // 2, 3))])
    order, nl = neighbours.build(x, 0.5 * cutoff, 0.0)
    xs = x[order]
    assert np.array_equal(nl.x_ref, xs)
    assert _rows(nl.start, nl.index) == _brute(xs, xs, cutoff, True)


def test_list_with_capped_cell_count(monkeypatch):
    """A runaway particle coarsens the grid (cell size > cutoff/2): still exact."""
    monkeypatch.setattr(neighbours, "MAX_CELLS", 64)
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(0.0, 1.0, (200, 3)), [[40.0, 40.0, 40.0]]])
    order, nl = neighbours.build(x, 0.1, 0.02)
    xs = x[order]
    assert _rows(nl.start, nl.index) == _brute(xs, xs, nl.cutoff, True)


def test_cross_pairs_equal_brute_force():
    rng = np.random.default_rng(7)
    xt = rng.uniform(0.0, 1.0, (300, 3))
    xg = rng.uniform(-0.2, 1.2, (150, 3))
    start, index = neighbours.cross_pairs(xt, xg, 0.15)
    assert _rows(start, index) == _brute(xt, xg, 0.15, False)


def test_rebuild_criterion():
    """Valid while 2 max displacement + 2 growth of h_max stays within the skin."""
    order, nl = neighbours.build(np.random.default_rng(1).uniform(0, 1, (50, 3)), 0.1, 0.04)
    assert not nl.needs_rebuild(0.1, 0.0199)
    assert nl.needs_rebuild(0.1, 0.0201)
    assert nl.needs_rebuild(0.1 + 0.0201, 0.0)
