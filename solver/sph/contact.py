"""The particle-surface contact law shared by walls and rigid bodies.

A particle of radius r (half its initial spacing) touches a surface when its
signed distance phi < r; the penetration g = r - phi gives a penalty normal force
    F_n = max(0, k g - c v_n),   k = f_k M dx0,   c = 2 zeta sqrt(k m),
with M the particle's P-wave modulus, so the contact spring is f_k times as stiff
as one particle layer and its time-step limit stays near the wave one. Friction
is Coulomb, regularised by the force that would stop the tangential slip within
1/eta steps:
    |F_t| = min(mu F_n, eta m |v_t| / dt)   against v_t,
so |F_t| <= mu F_n holds exactly and sticking creeps by O(dt F / m) per step.
"""
from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def contact_force(g, fb, n0, n1, n2, u0, u1, u2, k, c, mu, m, dt, eta):
    """Force (N) on a particle with penetration g (m; the penalty acts if > 0) along
    unit normal n (pointing out of the surface, into the particle), moving at u
    relative to the surface (m/s). fb (N, >= 0) is a normal push the surface
    already exerts by other means (wall ghosts); it counts towards friction only."""
    un = u0 * n0 + u1 * n1 + u2 * n2
    fp = max(0.0, k * g - c * un) if g > 0.0 else 0.0
    fn = fp + fb
    if fn <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    t0 = u0 - un * n0
    t1 = u1 - un * n1
    t2 = u2 - un * n2
    ut = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    ft = 0.0
    if ut > 0.0 and mu > 0.0:
        ft = min(mu * fn, eta * m * ut / dt) / ut
    return fp * n0 - ft * t0, fp * n1 - ft * t1, fp * n2 - ft * t2, fn


@njit(cache=True, inline="always")
def particle_radius(dx0):
    """Contact radius (m): half the initial spacing. Not shrunk with density: a foam
    crushed against a wall densifies along the load, not across it, and an
    isotropic shrink would let the particles slide into the gap it opens."""
    return 0.5 * dx0


@njit(cache=True, inline="always")
def penalty_constants(k_factor, zeta, pmod, dx0, m):
    """Penalty stiffness (N/m) and damping (N s/m) of one particle's contact."""
    kc = k_factor * pmod * dx0
    return kc, 2.0 * zeta * math.sqrt(kc * m)
