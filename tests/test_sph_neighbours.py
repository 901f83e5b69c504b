"""Neighbour lists against brute force.

The cell search (half-cutoff cells, contiguous x-runs, the half stencil) must find
exactly the pairs closer than the cutoff, each once (row i holds its j > i), no more,
no fewer, for clustered and spread clouds and for grids coarsened by the cell cap;
the sort order must be by cell, and the cross list (particles to wall ghosts) must
match brute force too. The scatter layout must cover every row a chunk writes.
"""
import numpy as np
import pytest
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


def _listed_once(nl):
    """Every row sorted by j > i, no pair twice."""
    for i in range(nl.start.size - 1):
        row = nl.index[nl.start[i]:nl.start[i + 1]]
        assert np.all(row > i) and np.all(np.diff(row) > 0)


@settings(max_examples=40, deadline=None)  # each example is a 343-particle brute force
@given(st.integers(0, 2 ** 31 - 1), st.integers(1, 12), st.floats(0.3, 3.0))
def test_deferred_rebuild_never_misses_a_pair(seed, movers, skins):
    """A lattice whose few movers travel up to 3 skins in random directions: whenever
    the list is kept (its movers' rows refreshed), no pair inside the support is
    missing from it, and none is listed twice."""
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
    keep = not nl.needs_rebuild(float(h.max()), disp, moved)
    inv = np.argsort(order)
    if keep:
        assert _missing_pairs(moved[inv], h, order, nl) == 0
        _listed_once(nl)
        _check_layout(nl)


def test_a_lone_fast_particle_has_its_rows_refreshed_not_the_list_rebuilt():
    """The simple bound (2 x displacement > skin) would rebuild as soon as one particle
    has gone 0.1 dx; instead that particle's rows are refreshed: its reference moves
    with it and the pairs its new reference has within the cutoff are added, once.
    Near a wall, with too many movers, or too far from the build it is rebuilt."""
    dx, skin = 1.0, 0.2
    g = np.arange(6) * dx
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    h = np.full(x.shape[0], 1.3 * dx)

    def fresh():
        order, nl = neighbours.build(x, 1.3, skin)
        xs = nl.x_ref.copy()
        return order, nl, xs, int(np.flatnonzero(np.all(xs == [2.0, 2.0, 2.0], axis=1))[0])

    order, nl, xs, i = fresh()
    pairs = nl.index.size
    xs[i, 0] += 0.15
    assert nl.needs_rebuild(1.3, 0.15)                      # the simple bound alone
    walls = (np.array([[1.5, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]))
    assert nl.needs_rebuild(1.3, 0.15, xs, walls)           # a wall plane 0.65 dx away
    assert nl.last_answer == neighbours.NEAR_WALL
    # the same small slide of a whole slab (36 particles, over MIN_MOVERS): rebuilt,
    # a block moving as one is cheaper rebuilt than refreshed
    slab = xs.copy()
    slab[np.isclose(nl.x_ref[:, 2], 2.0), 0] += 0.15
    assert neighbours.MIN_MOVERS < 36 and nl.needs_rebuild(1.3, 0.15, slab)
    assert nl.last_answer == neighbours.TOO_MANY
    assert not nl.needs_rebuild(1.3, 0.15, xs)
    assert nl.last_answer == neighbours.KEEP
    assert nl.refreshes == 1 and nl.refreshed_rows == 1
    assert np.array_equal(nl.x_ref[i], xs[i]) and np.array_equal(nl.x_build[i], x[order][i])
    # (4, 4, 2), (4, 0, 2), (4, 2, 4), (4, 2, 0): sqrt(8) = 2.83 dx from the build
    # position, 2.72 dx from the new reference, inside the cutoff 2.8 dx
    assert nl.added_pairs == 4 and nl.index.size == pairs + 4
    _listed_once(nl)
    _check_layout(nl)
    # measured from its new reference it has not moved: the list is valid as it is
    assert not nl.needs_rebuild(1.3, 0.0, xs) and nl.refreshes == 1
    # 0.28 dx diagonally: (4, 4, 2), 2.83 dx away at the build, is now 2.55 dx away
    # (inside the support 2.6 dx): missing from the built list, added by the refresh
    order, nl, xs, i = fresh()
    xs[i] = [2.2, 2.2, 2.0]
    assert np.linalg.norm(xs[i] - [4.0, 4.0, 2.0]) < 2.6
    assert _missing_pairs(xs[np.argsort(order)], h, order, nl) > 0
    assert not nl.needs_rebuild(1.3, 0.29, xs)
    assert _missing_pairs(xs[np.argsort(order)], h, order, nl) == 0
    _listed_once(nl)
    # past MAX_DEFER_SKINS skins from the build: rebuilt
    xs[i] = [2.0 + 4.1 * skin, 2.0, 2.0]
    assert nl.needs_rebuild(1.3, 0.63, xs)
    assert nl.last_answer == neighbours.TOO_FAR


def _pair_codes(x, radius, upper):
    """Codes i * n + j of the pairs i < j (`upper`: the strict upper triangle mask)
    closer than radius_i + radius_j."""
    d2 = sum((x[:, k, None] - x[None, :, k]) ** 2 for k in range(3))
    return np.flatnonzero(upper & (d2 < (radius[:, None] + radius[None, :]) ** 2))


@pytest.mark.parametrize("seed", [0, 1])
def test_refreshed_list_holds_every_pair_in_the_support_once_on_a_scrambled_moving_cloud(seed):
    """A jittered lattice in a random shear flow, with a few particles ten times as fast
    in random directions (a punch edge's shear band) and h growing, stepped 150 times
    the way the solver steps it: after every step, kept or refreshed or rebuilt (the
    rebuild re-sorts the particles), the list holds every pair inside the kernel
    support, h_i + h_j, against brute force, each once. The refreshes must do the
    work: far fewer rebuilds than steps that broke the simple bound."""
    rng = np.random.default_rng(seed)
    dx, skin, n_side = 1.0, 0.2, 7
    g = np.arange(n_side) * dx
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    x = x + rng.uniform(-0.1, 0.1, x.shape)
    n = x.shape[0]
    h = np.full(n, 1.3 * dx) * rng.uniform(0.97, 1.0, n)
    v = 0.002 * np.stack([x[:, 2], -x[:, 0], x[:, 1]], axis=1) + rng.normal(0.0, 0.002, (n, 3))
    fast = rng.choice(n, 6, replace=False)
    v[fast] = 0.05 * rng.normal(size=(6, 3))
    order, nl = neighbours.build(x, float(h.max()), skin)
    x, v, h = x[order], v[order], h[order]
    upper = np.triu(np.ones((n, n), dtype=bool), 1)
    rebuilds = broke = refreshes = 0
    for _ in range(150):
        x = x + v
        h = h * 1.0002
        disp = float(np.sqrt(((x - nl.x_ref) ** 2).sum(axis=1).max()))
        broke += 2.0 * disp + 2.0 * max(0.0, h.max() - nl.h_max) > nl.skin
        if nl.needs_rebuild(float(h.max()), disp, x):
            refreshes += nl.refreshes
            order, nl = neighbours.build(x, float(h.max()), skin)
            x, v, h = x[order], v[order], h[order]
            rebuilds += 1
        listed = np.bincount(np.repeat(np.arange(n), np.diff(nl.start)) * n + nl.index,
                             minlength=n * n)
        assert listed.max() == 1                                  # each pair once
        assert listed[_pair_codes(x, h, upper)].all()            # none missing
        _check_layout(nl)
    refreshes += nl.refreshes
    assert broke > 30 and refreshes > broke / 2
    assert rebuilds < broke / 3


