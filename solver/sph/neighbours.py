"""Neighbour search: particles sorted by cell, then a half Verlet list with a skin.

The list holds every pair closer than `cutoff` = 2 h_max + skin at build time, in
compressed-sparse-row form (`start`, `index`), each pair once: row i lists only its
neighbours j > i (a half list), so the pair passes evaluate a pair once and add it
to both particles. Sorting rows by cell index keeps neighbours close in memory,
which the pair passes depend on.

Each particle has a reference position `x_ref`, its position at the build. The list
holds every pair whose references are closer than the cutoff, so it is valid while
2 (largest displacement from a reference) + 2 (growth of h_max) <= skin. Past that,
a few fast particles (at a punch edge) used to force a rebuild of the whole list
every few steps. Now only the particles past half the remaining skin ("movers") are
refreshed (`NeighbourList.needs_rebuild`): each mover's reference moves to where it
is, and every pair of it with a particle whose reference is within the cutoff of
its new one is added to the list if missing (found through the build's cell grid,
searched as far as the references have drifted from their build positions). That
restores the bound, so a pair inside the support is never missing, and a refresh
costs a few hundred distance checks per mover instead of a list. Pairs are only
added: one that has separated stays listed until the next build, and gives exact
zeros past the kernel's support. The list is rebuilt instead when a particle that
has moved from its build position comes near a wall (the ghost list follows the
build), once any particle has moved `MAX_DEFER_SKINS` skins since the build (the
search radius grows with that drift, and the cell order goes stale), or when more
than `MAX_MOVER_SHARE` of the particles are movers at once (a block moving as one is
cheaper rebuilt).

The half passes scatter into j from several threads. Rows are cut into
`PAIR_CHUNKS` contiguous chunks; a chunk owns its rows, and its writes to rows past
its end (at most the list's bandwidth, a few cell layers) go to the chunk's own
overflow rows, added in chunk order afterwards (`overflow_layout`). The chunk count
is fixed, not the thread count, so results do not depend on the number of threads.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

#: Cells per dimension are capped so a runaway particle cannot allocate a huge grid.
MAX_CELLS = 1 << 22
#: Cells per cutoff length of the particle grid (the list build's search cells).
CELL_SPLIT = 2
#: Row chunks of the half pair passes (see the module docstring): enough to keep 2-8
#: threads busy; each adds about one list bandwidth of overflow rows.
PAIR_CHUNKS = 8
#: A list is rebuilt at the latest once a particle has moved this many skins since the
#: build: keeps the movers' refresh (its search radius grows with the drift of the
#: references) cheap and the cell order fresh.
MAX_DEFER_SKINS = 4.0
#: The movers' refresh gives up (and the list is rebuilt) past this share of the
#: particles, at least MIN_MOVERS: each mover costs ~900 distance checks, a rebuild
#: ~150 per particle plus the sort and the ghosts. At 8192 particles (the flat
#: indentation at 16 per 10 mm, one thread) a rebuild took 150 ms, a refresh of 400
#: movers (5 %) 18 ms and of 100 movers 8 ms; the punch face's block, ~100 particles
#: at 16 per 10 mm, used to exceed the 1 % the check had (a rebuild every ~200 steps).
MAX_MOVER_SHARE = 0.05
MIN_MOVERS = 16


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


@njit(cache=True, inline="always")
def _cell_xyz(c, nx, ny):
    """Cell coordinates of the linear (z-major) cell index c."""
    return c % nx, (c // nx) % ny, c // (nx * ny)


@njit(cache=True, parallel=True)
def _scan(x, cells, cstart, dims, reach, cutoff2, counts, offsets, index, fill):
    """Count (fill=False) or write (fill=True) the neighbours j > i of every particle,
    searching `reach` cells each way. Cells along x are consecutive in the sorted
    order, so each (z, y) row of the stencil is one contiguous run of candidates;
    rows sort by cell, so j > i lies in the half stencil z > cz, or z = cz and
    y > cy, or the particle's own row from i + 1 on."""
    nx, ny, nz = dims[0], dims[1], dims[2]
    for i in prange(x.shape[0]):
        cx, cy, cz = _cell_xyz(cells[i], nx, ny)
        x_lo = max(cx - reach, 0)
        x_hi = min(cx + reach, nx - 1)
        k = offsets[i] if fill else 0
        xi0, xi1, xi2 = x[i, 0], x[i, 1], x[i, 2]
        for z in range(cz, min(cz + reach + 1, nz)):
            y0 = cy if z == cz else max(cy - reach, 0)
            for y in range(y0, min(cy + reach + 1, ny)):
                row = (z * ny + y) * nx
                j0, j1 = cstart[row + x_lo], cstart[row + x_hi + 1]
                if z == cz and y == cy:
                    j0 = i + 1
                if fill:
                    for j in range(j0, j1):
                        rx = xi0 - x[j, 0]
                        ry = xi1 - x[j, 1]
                        rz = xi2 - x[j, 2]
                        if rx * rx + ry * ry + rz * rz < cutoff2:
                            index[k] = j
                            k += 1
                else:
                    # branch-free, so the count vectorises
                    for j in range(j0, j1):
                        rx = xi0 - x[j, 0]
                        ry = xi1 - x[j, 1]
                        rz = xi2 - x[j, 2]
                        k += rx * rx + ry * ry + rz * rz < cutoff2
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


#: Answers of the movers' check (`_movers`): the list can be kept once the movers'
#: rows are refreshed, or it must be rebuilt (why).
KEEP, NEAR_WALL, TOO_MANY, TOO_FAR = 0, 1, 3, 4


@njit(cache=True)
def _movers(x, x_ref, x_build, free2, wp, wn, wall_reach, max_movers, max_build):
    """(answer, movers): the rows that moved more than sqrt(free2) (m) from their own
    reference x_ref, and KEEP; or NEAR_WALL when a particle that moved that far since
    the build is within `wall_reach` (m) plus its displacement since the build of a
    wall plane (the ghost list follows the build), TOO_MANY past `max_movers` movers,
    TOO_FAR when a particle moved more than `max_build` (m) since the build."""
    n = x.shape[0]
    movers = np.empty(n, dtype=np.int64)
    count = 0
    d_build = 0.0
    for i in range(n):
        d2 = ((x[i, 0] - x_ref[i, 0]) ** 2 + (x[i, 1] - x_ref[i, 1]) ** 2
              + (x[i, 2] - x_ref[i, 2]) ** 2)
        if d2 > free2:
            movers[count] = i
            count += 1
        d_build = max(d_build, (x[i, 0] - x_build[i, 0]) ** 2 + (x[i, 1] - x_build[i, 1]) ** 2
                      + (x[i, 2] - x_build[i, 2]) ** 2)
    if count > max_movers:
        return TOO_MANY, movers[:0]
    d_build = math.sqrt(d_build)
    if d_build > max_build:
        return TOO_FAR, movers[:0]
    reach = wall_reach + d_build
    for i in range(n):
        d2 = ((x[i, 0] - x_build[i, 0]) ** 2 + (x[i, 1] - x_build[i, 1]) ** 2
              + (x[i, 2] - x_build[i, 2]) ** 2)
        if d2 <= free2:
            continue
        for w in range(wp.shape[0]):
            dw = ((x[i, 0] - wp[w, 0]) * wn[w, 0] + (x[i, 1] - wp[w, 1]) * wn[w, 1]
                  + (x[i, 2] - wp[w, 2]) * wn[w, 2])
            if dw < reach:
                return NEAR_WALL, movers[:0]
    return KEEP, movers[:count]


@njit(cache=True)
def _refresh(x, x_ref, movers, cells_lo, dims, size, cstart, cutoff2, search, start, index):
    """Move the movers' references to x, then return the pairs (a, b), a < b, with
    |x_ref_a - x_ref_b| < cutoff and a or b a mover, that the list lacks, sorted by
    (a, b), each once. Candidates come from the build's cells (origin cells_lo, cell
    size `size` m) within `search` (m: the cutoff plus the largest distance of a
    reference from its build position) of each mover's new reference."""
    n = x.shape[0]
    nx, ny, nz = dims[0], dims[1], dims[2]
    is_mover = np.zeros(n, dtype=np.bool_)
    for m in movers:
        is_mover[m] = True
        for k in range(3):
            x_ref[m, k] = x[m, k]
    reach = int(math.ceil(search / size))
    pa = np.empty(64, dtype=np.int64)
    pb = np.empty(64, dtype=np.int64)
    found = 0
    for m in movers:
        cx = min(max(int((x_ref[m, 0] - cells_lo[0]) / size), 0), nx - 1)
        cy = min(max(int((x_ref[m, 1] - cells_lo[1]) / size), 0), ny - 1)
        cz = min(max(int((x_ref[m, 2] - cells_lo[2]) / size), 0), nz - 1)
        x_lo = max(cx - reach, 0)
        x_hi = min(cx + reach, nx - 1)
        for z in range(max(cz - reach, 0), min(cz + reach + 1, nz)):
            for y in range(max(cy - reach, 0), min(cy + reach + 1, ny)):
                row = (z * ny + y) * nx
                for j in range(cstart[row + x_lo], cstart[row + x_hi + 1]):
                    # a pair of two movers is the smaller one's to find
                    if j == m or (is_mover[j] and j < m):
                        continue
                    r2 = ((x_ref[m, 0] - x_ref[j, 0]) ** 2 + (x_ref[m, 1] - x_ref[j, 1]) ** 2
                          + (x_ref[m, 2] - x_ref[j, 2]) ** 2)
                    if r2 >= cutoff2:
                        continue
                    a, b = min(m, j), max(m, j)
                    listed = False
                    for k in range(start[a], start[a + 1]):
                        if index[k] == b:
                            listed = True
                            break
                    if listed:
                        continue
                    if found == pa.size:
                        pa = np.concatenate((pa, np.empty_like(pa)))
                        pb = np.concatenate((pb, np.empty_like(pb)))
                    pa[found] = a
                    pb[found] = b
                    found += 1
    key = np.argsort(pa[:found] * n + pb[:found])
    return pa[:found][key], pb[:found][key]


@njit(cache=True)
def _insert_pairs(start, index, pa, pb):
    """The half list with the pairs (pa, pb) (sorted by (a, b), none listed yet) added:
    (start, index); each row stays sorted by j."""
    n = start.size - 1
    new_start = np.empty(n + 1, dtype=np.int64)
    new_index = np.empty(index.size + pa.size, dtype=index.dtype)
    new_start[0] = 0
    p = 0
    k = 0
    for i in range(n):
        o = start[i]
        o_end = start[i + 1]
        while o < o_end or (p < pa.size and pa[p] == i):
            if p < pa.size and pa[p] == i and (o == o_end or pb[p] < index[o]):
                new_index[k] = pb[p]
                p += 1
            else:
                new_index[k] = index[o]
                o += 1
            k += 1
        new_start[i + 1] = k
    return new_start, new_index


def overflow_layout(start: np.ndarray, index: np.ndarray,
                    nchunk: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Chunk bounds (nchunk + 1,), the end of each chunk's reach (nchunk,: one past
    the largest row it writes, at least its own end) and its overflow rows' offsets
    (nchunk + 1,) for a half list: chunk c writes rows >= its end into overflow rows
    off[c] .. off[c + 1]."""
    n = start.size - 1
    lo = (n * np.arange(nchunk + 1)) // nchunk
    top = lo[1:].copy()
    for c in range(nchunk):
        seg = index[start[lo[c]]:start[lo[c + 1]]]
        if seg.size:
            top[c] = max(top[c], int(seg.max()) + 1)
    off = np.zeros(nchunk + 1, dtype=np.int64)
    np.cumsum(top - lo[1:], out=off[1:])
    return lo.astype(np.int64), top.astype(np.int64), off


@dataclass
class NeighbourList:
    """Half CSR neighbour list: the neighbours j > i of i are index[start[i]:start[i+1]]
    (int32 rows: half the memory traffic of int64 in the gather-bound pair passes),
    each row sorted by j.

    x_build (n, 3) m: the positions the list was built from; x_ref (n, 3) m: each
    particle's reference, its build position until its rows are refreshed
    (`needs_rebuild`), then where it was at its last refresh; ref_spread (m): the
    largest distance of a reference from its build position.
    chunk_lo, chunk_top, overflow_off: the scatter layout (`overflow_layout`);
    overflow: scratch rows (overflow_off[-1], width) the pair passes write into;
    cells, cstart, dims, cells_lo, cell_size: the build's cell grid (for the movers).
    refreshes, refreshed_rows, added_pairs: what the refreshes did since the build.
    `gradient_buffers` holds the velocity-gradient pass's buffers, made on first use."""

    start: np.ndarray
    index: np.ndarray
    cutoff: float
    skin: float
    h_max: float
    x_build: np.ndarray
    x_ref: np.ndarray
    chunk_lo: np.ndarray
    chunk_top: np.ndarray
    overflow_off: np.ndarray
    overflow: np.ndarray
    cells: np.ndarray
    cstart: np.ndarray
    dims: np.ndarray
    cells_lo: np.ndarray
    cell_size: float
    ref_spread: float = 0.0
    refreshes: int = 0
    refreshed_rows: int = 0
    added_pairs: int = 0
    #: the movers' check's last answer (KEEP, NEAR_WALL, ...; None: not asked)
    last_answer: int | None = None
    _buffers: dict = field(default_factory=dict, repr=False)

    def gradient_buffers(self, width: int) -> tuple[np.ndarray, np.ndarray]:
        """Scratch of a pair pass that writes rows and overflow into one buffer
        (forces._gradient_half): (n + overflow rows, width) sums and (chunks, 8, longest
        row) pair geometry, made once per list and `width`."""
        if width not in self._buffers:
            n = self.start.size - 1
            longest = int(np.diff(self.start).max()) if n else 0
            self._buffers[width] = (
                np.empty((n + int(self.overflow_off[-1]), width)),
                np.empty((self.chunk_lo.size - 1, 8, max(1, longest))))
        return self._buffers[width]

    def needs_rebuild(self, h_max: float, max_disp: float, x: np.ndarray | None = None,
                      walls: tuple | None = None, wall_shift: float = 0.0) -> bool:
        """True when the list must be rebuilt for no pair closer than h_i + h_j to be
        missing; False when it is valid as it is, or once the movers' rows have been
        refreshed in place (`x` given: the module docstring).

        h_max (m): the largest smoothing length now; max_disp (m): the largest particle
        displacement from its reference (x_ref) plus `wall_shift` (m, what the wall
        ghosts moved since the build). With the positions `x` (m) and the walls' (points,
        normals) the movers are refreshed where they can be; without them it is the
        simple bound alone."""
        self.last_answer = None
        grow = 2.0 * max(0.0, h_max - self.h_max)
        if 2.0 * max_disp + grow <= self.skin:
            return False
        if x is None:
            return True
        # a particle within `free` of its reference is within the simple bound of
        # any other such particle
        free = 0.5 * (self.skin - grow - 2.0 * wall_shift)
        if free <= 0.0:
            return True
        wp, wn = walls if walls is not None else (np.zeros((0, 3)), np.zeros((0, 3)))
        most = max(MIN_MOVERS, int(MAX_MOVER_SHARE * x.shape[0]))
        # a particle this close to a wall may need a ghost the ghost list lacks
        wall_reach = self.cutoff + 2.0 * wall_shift
        answer, movers = _movers(x, self.x_ref, self.x_build, free * free, wp, wn, wall_reach,
                                 most, MAX_DEFER_SKINS * self.skin)
        self.last_answer = int(answer)
        if answer != KEEP:
            return True
        self._refresh(x, movers)
        return False

    def _refresh(self, x: np.ndarray, movers: np.ndarray) -> None:
        """Move the movers' references to `x` and add the pairs they now lack."""
        if movers.size == 0:
            return
        moved = float(np.sqrt(((x[movers] - self.x_build[movers]) ** 2).sum(axis=1).max()))
        self.ref_spread = max(self.ref_spread, moved)
        pa, pb = _refresh(x, self.x_ref, movers, self.cells_lo, self.dims, self.cell_size,
                          self.cstart, self.cutoff ** 2, self.cutoff + self.ref_spread,
                          self.start, self.index)
        self.refreshes += 1
        self.refreshed_rows += int(movers.size)
        if pa.size == 0:
            return
        self.added_pairs += int(pa.size)
        self.start, self.index = _insert_pairs(self.start, self.index, pa, pb)
        self.chunk_lo, self.chunk_top, self.overflow_off = overflow_layout(
            self.start, self.index, self.chunk_lo.size - 1)
        self.overflow = np.zeros((int(self.overflow_off[-1]), self.overflow.shape[1]))
        self._buffers.clear()

    @property
    def mean_neighbours(self) -> float:
        """Neighbours per particle (each pair counts for both)."""
        return 2.0 * self.index.size / max(1, self.start.size - 1)


def build(x: np.ndarray, h_max: float, skin: float,
          width: int = 15) -> tuple[np.ndarray, NeighbourList]:
    """Sort order by cell and the half neighbour list of the sorted positions `x[order]`;
    `width`: columns of the scatter scratch (the widest pair pass's accumulators).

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
    dummy = np.zeros(1, dtype=np.int32)
    _scan(xs, cells, cstart, dims, reach, cutoff * cutoff, counts, counts, dummy, False)
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    index = np.empty(int(start[-1]), dtype=np.int32)
    _scan(xs, cells, cstart, dims, reach, cutoff * cutoff, counts, start, index, True)
    chunk_lo, chunk_top, off = overflow_layout(start, index, PAIR_CHUNKS)
    return order, NeighbourList(start=start, index=index, cutoff=cutoff, skin=skin,
                                h_max=h_max, x_build=xs, x_ref=xs.copy(), chunk_lo=chunk_lo,
                                chunk_top=chunk_top, overflow_off=off,
                                overflow=np.zeros((int(off[-1]), width)), cells=cells,
                                cstart=cstart, dims=dims, cells_lo=lo, cell_size=float(size))
