"""Wendland C2 kernel in 3D, support radius 2h.

    W(q)   = sigma / h^3 (1 - q/2)^4 (2 q + 1),      q = r / h in [0, 2]
    dW/dr  = -5 sigma / h^4 q (1 - q/2)^3,           sigma = 21 / (16 pi)

Wendland C2 has no pairing instability at the large neighbour counts a solid
needs (~70 at h = 1.3 dx) and is positive definite in Fourier space, on a lattice.
A crushing foam does not stay one: compacted along the load (Poisson ratio ~0), its
spacing in that direction falls as rho0/rho while h, which follows the density, falls
only as (rho0/rho)^(1/3), so past rho/rho0 ~ 1.9 the neighbours along the load sit
inside the kernel's inflection point (q = 1/2, where |dW/dr| is largest). There a
compressed pair's repulsion (sigma / rho^2) grad W falls as the pair closes: a negative
stiffness (Swegle, Hicks & Attaway 1995, the compressive branch of their criterion
sigma W'' > 0), and such pairs close to a few hundredths of a spacing.
`dw_dr_over_r_momentum` holds |dW/dr| at its largest value inside q = 1/2 (Thomas &
Couchman 1992) for the momentum equation: a closing pair's repulsion no longer falls,
and every pair at q >= 1/2 gets the kernel's own gradient, to the bit.
"""
from __future__ import annotations

import math

from numba import njit

SIGMA_3D = 21.0 / (16.0 * math.pi)
SUPPORT = 2.0
#: q of the inflection point of W, where |dW/dq| = 5 sigma q (1 - q/2)^3 / h^3 peaks.
Q_INFLECTION = 0.5
#: q (1 - q/2)^3 at the inflection point: |dW/dr| there is 5 sigma / h^4 times this.
_PEAK_SLOPE = Q_INFLECTION * (1.0 - 0.5 * Q_INFLECTION) ** 3
#: Below this q a pair is treated as at this q (coincident particles: no 0/0).
_Q_FLOOR = 1e-9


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


@njit(cache=True, inline="always")
def dw_dr_over_r_momentum(q, inv_h):
    """`dw_dr_over_r_inv` with |dW/dr| held at its peak inside the inflection point
    (q < Q_INFLECTION; Thomas & Couchman 1992; see the module doc): the gradient the
    momentum equation uses (1/m^5). For q >= Q_INFLECTION it is dw_dr_over_r_inv's
    expression, evaluated the same way."""
    t = max(0.0, 1.0 - 0.5 * q)
    ih2 = inv_h * inv_h
    if q < Q_INFLECTION:
        return -5.0 * SIGMA_3D * ih2 * ih2 * inv_h * (_PEAK_SLOPE / max(q, _Q_FLOOR))
    return -5.0 * SIGMA_3D * ih2 * ih2 * inv_h * t * t * t
