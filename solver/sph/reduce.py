"""Deterministic parallel reductions: each prange iteration owns one chunk of rows."""
from __future__ import annotations

from numba import njit

#: Number of chunks for reductions; enough to balance 2-16 threads.
NCHUNK = 64


@njit(cache=True, inline="always")
def chunk_bounds(n, nchunk, c):
    """Rows [lo, hi) of chunk c of n rows split into nchunk chunks."""
    return (n * c) // nchunk, (n * (c + 1)) // nchunk
