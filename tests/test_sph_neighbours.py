"""Neighbour lists against brute force.

The cell search (half-cutoff cells, contiguous x-runs, the half stencil) must find
exactly the pairs closer than the cutoff, each once (row i holds its j > i), no more,
no fewer, for clustered and spread clouds and for grids coarsened by the cell cap;
the sort order must be by cell, and the cross list (particles to wall ghosts) must
match brute force too. The scatter layout must cover every row a chunk writes.
"""
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from solver.sph import neighbours


def _brute(xt, xs, cutoff, same):
    d2 = ((xt[:, None, :] - xs[None, :, :]) ** 2).sum(axis=2)
    close = d2 < cutoff * cutoff
    if same:
        close = np.triu(close, 1)  # the half list: each pair once, in its lower row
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
    _check_layout(nl)


def _check_layout(nl):
    """Each chunk's writes (its rows and their listed j) lie inside its own rows or
    its overflow rows."""
    lo, top, off = nl.chunk_lo, nl.chunk_top, nl.overflow_off
    for c in range(lo.size - 1):
        seg = nl.index[nl.start[lo[c]]:nl.start[lo[c + 1]]]
        assert top[c] >= lo[c + 1]
        assert seg.size == 0 or seg.max() < top[c]
        assert off[c + 1] - off[c] == top[c] - lo[c + 1]
    assert nl.overflow.shape[0] == off[-1]


def test_list_with_capped_cell_count(monkeypatch):
    """A runaway particle coarsens the grid (cell size > cutoff/2): still exact."""
    monkeypatch.setattr(neighbours, "MAX_CELLS", 64)
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(0.0, 1.0, (200, 3)), [[40.0, 40.0, 40.0]]])
    order, nl = neighbours.build(x, 0.1, 0.02)
    xs = x[order]
    assert _rows(nl.start, nl.index) == _brute(xs, xs, nl.cutoff, True)
    _check_layout(nl)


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


def _missing_pairs(x, h, order, nl):
    """Pairs now inside the kernel support (|r| < h_i + h_j) that the list lacks."""
    xs, hs = x[order], h[order]
    d2 = ((xs[:, None, :] - xs[None, :, :]) ** 2).sum(axis=2)
    inside = np.triu(d2 < (hs[:, None] + hs[None, :]) ** 2, 1)
    listed = np.zeros_like(inside)
    for i in range(xs.shape[0]):
        listed[i, nl.index[nl.start[i]:nl.start[i + 1]]] = True
    return int((inside & ~listed).sum())


@settings(max_examples=40, deadline=None)  # each example is a 343-particle brute force
@given(st.integers(0, 2 ** 31 - 1), st.integers(1, 12), st.floats(0.3, 3.0))
def test_deferred_rebuild_never_misses_a_pair(seed, movers, skins):
    """A lattice whose few movers travel up to 3 skins in random directions: whenever
    the check keeps the list, no pair inside the support is missing from it."""
    rng = np.random.default_rng(seed)
    dx, hf, skin = 1.0, 1.3, 0.2
    g = np.arange(7) * dx
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    x = x + rng.normal(0.0, 0.02, x.shape)
    h = np.full(x.shape[0], hf * dx)
    order, nl = neighbours.build(x, float(h.max()), skin * dx)
    moved = x[order].copy()
    pick = rng.choice(x.shape[0], movers, replace=False)
    step = rng.normal(size=(movers, 3))
    moved[pick] += skins * skin * dx * step / np.linalg.norm(step, axis=1)[:, None]
    disp = float(np.linalg.norm(moved - nl.x_ref, axis=1).max())
    keep = not nl.needs_rebuild(float(h.max()), disp, moved, h[order])
    inv = np.argsort(order)
    if keep:
        assert _missing_pairs(moved[inv], h, order, nl) == 0


def test_a_lone_fast_particle_defers_the_rebuild_until_it_meets_a_new_neighbour(monkeypatch):
    """The simple bound (2 x displacement > skin) would rebuild as soon as one particle
    has gone 0.1 dx; the check keeps the list while that particle only slides inside
    its own gap, and asks for the rebuild once it is inside the support of a particle
    it was not listed with; near a wall it falls back to the simple bound."""
    dx, skin = 1.0, 0.2
    g = np.arange(6) * dx
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    h = np.full(x.shape[0], 1.3 * dx)
    order, nl = neighbours.build(x, 1.3, skin)
    xs = nl.x_ref.copy()
    i = int(np.flatnonzero(np.all(xs == [2.0, 2.0, 2.0], axis=1))[0])
    # 0.15 dx along +x: nobody new comes within 2.6 dx (the next lattice shell is at
    # sqrt(8) dx = 2.83 dx, 0.23 dx beyond the support)
    xs[i, 0] += 0.15
    assert nl.needs_rebuild(1.3, 0.15)                      # the simple bound alone
    assert not nl.needs_rebuild(1.3, 0.15, xs, h)
    walls = (np.array([[1.5, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]))
    assert nl.needs_rebuild(1.3, 0.15, xs, h, walls)        # a wall plane 0.65 dx away
    # the same small slide of a whole slab (36 particles, over MIN_MOVERS): rebuilt,
    # a block moving as one is cheaper rebuilt than checked every step
    slab = xs.copy()
    slab[np.isclose(nl.x_ref[:, 2], 2.0), 0] += 0.15
    assert neighbours.MIN_MOVERS < 36 and nl.needs_rebuild(1.3, 0.15, slab, h)
    monkeypatch.setattr(neighbours, "MIN_MOVERS", 36)     # no pair is missing there
    assert not nl.needs_rebuild(1.3, 0.15, slab, h)
    monkeypatch.undo()
    # 0.28 dx diagonally: (4, 4, 2), 2.83 dx away at the build, is now 2.55 dx away
    xs[i] = [2.2, 2.2, 2.0]
    assert np.linalg.norm(xs[i] - [4.0, 4.0, 2.0]) < 2.6
    assert nl.needs_rebuild(1.3, 0.29, xs, h)
    assert _missing_pairs(xs[np.argsort(order)], h, order, nl) > 0
