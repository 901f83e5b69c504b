"""Wendland C2 kernel in 3D, support radius 2h.

    W(q)   = sigma / h^3 (1 - q/2)^4 (2 q + 1),      q = r / h in [0, 2]
    dW/dr  = -5 sigma / h^4 q (1 - q/2)^3,           sigma = 21 / (16 pi)

Wendland C2 has no pairing instability at the large neighbour counts a solid
needs (~70 at h = 1.3 dx) and is positive definite in Fourier space.
"""
from __future__ import annotations

import math

from numba import njit

SIGMA_3D = 21.0 / (16.0 * math.pi)
SUPPORT = 2.0


@njit(cache=True, inline="always")
def w(q, h):
    """Kernel value (1/m^3) at q = r/h for smoothing length h (m)."""
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    t2 = t * t
    return SIGMA_3D / (h * h * h) * t2 * t2 * (2.0 * q + 1.0)


@njit(cache=True, inline="always")
def dw_dr_over_r(q, h):
    """(dW/dr) / r (1/m^5): multiply by the separation vector to get grad W."""
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    h2 = h * h
    return -5.0 * SIGMA_3D / (h2 * h2 * h) * t * t * t


@njit(cache=True, inline="always")
def dw_dr_over_r_inv(q, inv_h):
    """(dW/dr) / r (1/m^5) from q and 1/h: multiplications only, for the pair loops."""
    t = max(0.0, 1.0 - 0.5 * q)
    ih2 = inv_h * inv_h
    return -5.0 * SIGMA_3D * ih2 * ih2 * inv_h * t * t * t
