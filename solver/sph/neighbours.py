"""Neighbour search: particles sorted by cell, then a Verlet list with a skin.

The list holds every pair closer than `cutoff` = 2 h_max + skin at build time, in
compressed-sparse-row form (`start`, `index`), both directions. It stays valid as
long as 2 (largest displacement since the build) + 2 (growth of h_max) <= skin, so
it is rebuilt only then (`NeighbourList.needs_rebuild`). Sorting rows by cell
index keeps neighbours close in memory, which the pair passes depend on.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange

#: Cells per dimension are capped so a runaway particle cannot allocate a huge grid.
MAX_CELLS = 1 << 22
#: Cells per cutoff length of the particle grid (the list build's search cells).
CELL_SPLIT = 2


def cell_grid(x: np.ndarray, cutoff: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Grid origin (3,), cells per axis (3,) int64 and cell size (m) covering `x`."""
    lo = x.min(axis=0) - 1e-9
    span = x.max(axis=0) - lo + 1e-9
    size = cutoff
    dims = np.maximum(1, np.ceil(span / size)).astype(np.int64)
    while np.prod(dims) > MAX_CELLS:
        size *= 1.5
        dims = np.maximum(1, np.ceil(span / size)).astype(np.int64)
    return lo, dims, size


@njit(cache=True, parallel=True)
def cell_index(x, lo, dims, size, out):
    """Linear cell index (z-major) of every particle."""
    for i in prange(x.shape[0]):
        cx = min(int((x[i, 0] - lo[0]) / size), dims[0] - 1)
        cy = min(int((x[i, 1] - lo[1]) / size), dims[1] - 1)
        cz = min(int((x[i, 2] - lo[2]) / size), dims[2] - 1)
        out[i] = (cz * dims[1] + cy) * dims[0] + cx


@njit(cache=True)
def cell_starts(cells_sorted, ncell):
    """First row of each cell in a cell-sorted particle array (ncell + 1,)."""
    start = np.zeros(ncell + 1, dtype=np.int64)
    for c in cells_sorted:
        start[c + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    return start


@njit(cache=True, parallel=True)
def _scan(x, cells, cstart, dims, reach, cutoff2, counts, offsets, index, fill):
    """Count (fill=False) or write (fill=True) the neighbours of every particle,
    searching `reach` cells each way. Cells along x are consecutive in the sorted
    order, so each (z, y) row of the stencil is one contiguous run of candidates."""
    nx, ny, nz = dims[0], dims[1], dims[2]
    for i in prange(x.shape[0]):
        c = cells[i]
        cx = c % nx
        cy = (c // nx) % ny
        cz = c // (nx * ny)
        x_lo = max(cx - reach, 0)
        x_hi = min(cx + reach, nx - 1)
        k = offsets[i] if fill else 0
        xi0, xi1, xi2 = x[i, 0], x[i, 1], x[i, 2]
        for z in range(max(cz - reach, 0), min(cz + reach + 1, nz)):
            for y in range(max(cy - reach, 0), min(cy + reach + 1, ny)):
                row = (z * ny + y) * nx
                j0, j1 = cstart[row + x_lo], cstart[row + x_hi + 1]
                if fill:
                    for j in range(j0, j1):
                        rx = xi0 - x[j, 0]
                        ry = xi1 - x[j, 1]
                        rz = xi2 - x[j, 2]
                        if rx * rx + ry * ry + rz * rz < cutoff2 and j != i:
                            index[k] = j
                            k += 1
                else:
                    # branch-free, so the count vectorises
                    for j in range(j0, j1):
                        rx = xi0 - x[j, 0]
                        ry = xi1 - x[j, 1]
                        rz = xi2 - x[j, 2]
                        k += (rx * rx + ry * ry + rz * rz < cutoff2) and j != i
        if not fill:
            counts[i] = k


@njit(cache=True, parallel=True)
def _scan_cross(xt, xs_sorted, src_order, lo, dims, size, cstart, cutoff2, counts, offsets,
                index, fill):
    """Count or write, for each target, the sources (original indices) within the cutoff."""
    nx, ny, nz = dims[0], dims[1], dims[2]
    for i in prange(xt.shape[0]):
        cx = min(max(int((xt[i, 0] - lo[0]) / size), 0), nx - 1)
        cy = min(max(int((xt[i, 1] - lo[1]) / size), 0), ny - 1)
        cz = min(max(int((xt[i, 2] - lo[2]) / size), 0), nz - 1)
        k = offsets[i] if fill else 0
        for z in range(max(cz - 1, 0), min(cz + 2, nz)):
            for y in range(max(cy - 1, 0), min(cy + 2, ny)):
                for xx in range(max(cx - 1, 0), min(cx + 2, nx)):
                    cc = (z * ny + y) * nx + xx
                    for jj in range(cstart[cc], cstart[cc + 1]):
                        rx = xt[i, 0] - xs_sorted[jj, 0]
                        ry = xt[i, 1] - xs_sorted[jj, 1]
                        rz = xt[i, 2] - xs_sorted[jj, 2]
                        if rx * rx + ry * ry + rz * rz < cutoff2:
                            if fill:
                                index[k] = src_order[jj]
                            k += 1
        if not fill:
            counts[i] = k


def cross_pairs(xt: np.ndarray, xs: np.ndarray, cutoff: float) -> tuple[np.ndarray, np.ndarray]:
    """CSR (start, index) of the sources `xs` within `cutoff` (m) of each target `xt`."""
    n = xt.shape[0]
    start = np.zeros(n + 1, dtype=np.int64)
    if xs.shape[0] == 0:
        return start, np.zeros(0, dtype=np.int64)
    lo, dims, size = cell_grid(np.concatenate([xt, xs]), cutoff)
    cells = np.empty(xs.shape[0], dtype=np.int64)
    cell_index(xs, lo, dims, size, cells)
    order = np.argsort(cells, kind="stable")
    xs_sorted = np.ascontiguousarray(xs[order])
    cstart = cell_starts(np.ascontiguousarray(cells[order]), int(np.prod(dims)))
    counts = np.zeros(n, dtype=np.int64)
    dummy = np.zeros(1, dtype=np.int64)
    args = (xt, xs_sorted, order.astype(np.int64), lo, dims, size, cstart, cutoff * cutoff)
    _scan_cross(*args, counts, dummy, dummy, False)
    np.cumsum(counts, out=start[1:])
    index = np.empty(int(start[-1]), dtype=np.int64)
    _scan_cross(*args, counts, start, index, True)
    return start, index


@dataclass
class NeighbourList:
    """CSR neighbour list: neighbours of i are index[start[i]:start[i+1]]."""

    start: np.ndarray
    index: np.ndarray
    cutoff: float
    skin: float
    h_max: float
    x_ref: np.ndarray

    def needs_rebuild(self, h_max: float, max_disp: float) -> bool:
        """True when a pair closer than 2 h could be missing from the list."""
        return 2.0 * max_disp + 2.0 * max(0.0, h_max - self.h_max) > self.skin

    @property
    def mean_neighbours(self) -> float:
        return self.index.size / max(1, self.start.size - 1)


def build(x: np.ndarray, h_max: float, skin: float) -> tuple[np.ndarray, NeighbourList]:
    """Sort order by cell and the neighbour list of the sorted positions `x[order]`.

    The caller must reorder its particle arrays by `order` before using the list."""
    cutoff = 2.0 * h_max + skin
    # cells of half the cutoff, searched two each way: 125 half-cells hold ~40 %
    # fewer candidates than 27 full ones around the cutoff sphere
    lo, dims, size = cell_grid(x, cutoff / CELL_SPLIT)
    reach = int(np.ceil(cutoff / size - 1e-12))
    cells = np.empty(x.shape[0], dtype=np.int64)
    cell_index(x, lo, dims, size, cells)
    order = np.argsort(cells, kind="stable")
    xs = np.ascontiguousarray(x[order])
    cells = np.ascontiguousarray(cells[order])
    cstart = cell_starts(cells, int(np.prod(dims)))
    n = x.shape[0]
    counts = np.zeros(n, dtype=np.int64)
    dummy = np.zeros(1, dtype=np.int64)
    _scan(xs, cells, cstart, dims, reach, cutoff * cutoff, counts, dummy, dummy, False)
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    index = np.empty(int(start[-1]), dtype=np.int64)
    _scan(xs, cells, cstart, dims, reach, cutoff * cutoff, counts, start, index, True)
    return order, NeighbourList(start=start, index=index, cutoff=cutoff, skin=skin,
                                h_max=h_max, x_ref=xs)
