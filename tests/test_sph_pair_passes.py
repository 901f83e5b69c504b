"""The half-list velocity-gradient pass against a direct sum over all pairs.

The pass (forces.gradient_pairs) evaluates each pair once, scatters the j side into
rows owned by later chunks through overflow rows, and merges those in chunk order;
these tests check the sums that come out against the definition, term by term."""
import numba
import numpy as np
import pytest

from solver.sph import neighbours
from solver.sph.forces import NVG, gradient_pairs
from solver.sph.kernel import SIGMA_3D


def _cloud(per_edge=10, seed=3):
    """A jittered lattice (spacing 1 mm) with random velocities and smoothing lengths,
    sorted by the neighbour build; its half list has overflow rows in most chunks."""
    rng = np.random.default_rng(seed)
    dx = 1e-3
    g = (np.arange(per_edge) + 0.5) * dx
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    x += rng.uniform(-0.2, 0.2, x.shape) * dx
    h = 1.3 * dx * rng.uniform(0.95, 1.05, x.shape[0])
    order, nl = neighbours.build(x, float(h.max()), 0.2 * dx)
    x = np.ascontiguousarray(x[order])
    h = np.ascontiguousarray(h[order])
    v = rng.normal(0.0, 0.1, x.shape)
    vols = rng.uniform(0.9, 1.1, x.shape[0]) * dx ** 3
    return x, v, h, vols, nl


def _direct(x, v, h, vols):
    """sum_j V_j (v_j - v_i) (x) grad_i W_ij (9, row-major) and
    sum_j V_j (x_j - x_i) (x) grad_i W_ij (xx, yy, zz, xy, yz, zx) of every particle,
    grad_i W = F r, F = (dW/dr)/r of the Wendland C2 kernel at h_ij = (h_i + h_j)/2."""
    r = x[:, None, :] - x[None, :, :]
    hij = 0.5 * (h[:, None] + h[None, :])
    q = np.linalg.norm(r, axis=2) / hij
    t = np.maximum(0.0, 1.0 - 0.5 * q)
    F = -5.0 * SIGMA_3D / hij ** 5 * t ** 3
    np.fill_diagonal(F, 0.0)
    gw = F[:, :, None] * r                              # grad_i W_ij
    dv = v[None, :, :] - v[:, None, :]                  # v_j - v_i
    L = np.einsum("j,ija,ijb->iab", vols, dv, gw).reshape(-1, 9)
    M = np.einsum("j,ija,ijb->iab", vols, -r, gw)
    m = np.stack([M[:, 0, 0], M[:, 1, 1], M[:, 2, 2], M[:, 0, 1], M[:, 1, 2], M[:, 2, 0]], 1)
    return np.concatenate([L, m], axis=1)


def test_half_list_gradient_sums_equal_the_direct_sum():
    x, v, h, vols, nl = _cloud()
    # the case exercises the scatter: later chunks' rows are written through overflow
    assert nl.overflow_off[-1] > 0
    out = np.full((x.shape[0], NVG), np.nan)
    gradient_pairs(x, v, h, vols, nl, out)
    ref = _direct(x, v, h, vols)
    # round-off of ~70 terms of either sign: 1e-12 of the column's largest term
    scale = np.abs(ref).max(axis=0)
    assert np.all(np.abs(out - ref) <= 1e-12 * scale)


def test_gradient_pass_repeats_itself_and_does_not_depend_on_threads():
    """Buffers are reused between calls (each call must clear them) and the sums are
    taken in chunk order, not thread order: bit for bit the same every time."""
    x, v, h, vols, nl = _cloud(seed=5)
    first = np.empty((x.shape[0], NVG))
    gradient_pairs(x, v, h, vols, nl, first)
    again = np.empty_like(first)
    gradient_pairs(x, v, h, vols, nl, again)
    assert np.array_equal(first, again)
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one numba thread: the thread-count comparison needs two")
    prev = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = np.empty_like(first)
        gradient_pairs(x, v, h, vols, nl, one)
        numba.set_num_threads(2)
        two = np.empty_like(first)
        gradient_pairs(x, v, h, vols, nl, two)
    finally:
        numba.set_num_threads(prev)
    assert np.array_equal(one, two) and np.array_equal(one, first)
