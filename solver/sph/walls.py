"""Rigid planar walls: a point and a unit normal pointing into the specimen.

The wall's normal traction comes from the mirror ghosts (ghosts.py); a penalty
spring (contact.py) backs it up against penetration and Coulomb friction acts
on the sum of both.

The study's confinement is five walls (bottom and four sides, top free); a wall
can also move with a prescribed velocity (a platen). Forces on each wall are
summed per step for output and for the quasi-static energy balance.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from solver.materials.layout import P_G, P_K

from .contact import contact_force, particle_radius, penalty_constants
from .errors import SPHInputError
from .reduce import chunk_bounds

#: The wall penalty's radius over the particle's contact radius under the
#: energy-consistent momentum form. Its wall images (edges and corners included) carry
#: a uniform stress's traction exactly (tests/test_sph_consistent_form.py), so the
#: penalty is only a backup against penetration, acting within a quarter of the initial
#: spacing (the image then half a spacing away). At the full radius (half the initial
#: spacing, 1.0) it pushes the first layer off a wall as soon as the lattice is
#: compressed towards it (at 30 % confined strain the half spacing is 0.37 of it): the
#: confined block's platen then read 6.5 % high, a quarter of its force the penalty's,
#: against 1.2 % with the backup radius (README, "The energy-consistent momentum form").
CONSISTENT_RADIUS_FACTOR = 0.5


@dataclass
class Wall:
    """A plane through `point` (m) with inward unit `normal`, moving at `velocity` (m/s)."""

    point: np.ndarray
    normal: np.ndarray
    friction: float = 0.15
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    name: str = "wall"

    def __post_init__(self):
        self.point = np.asarray(self.point, dtype=float).reshape(3)
        nrm = np.asarray(self.normal, dtype=float).reshape(3)
        length = float(np.linalg.norm(nrm))
        if not np.isfinite(length) or length == 0.0:
            raise SPHInputError(f"{self.name}.normal", tuple(nrm), "a non-zero finite vector")
        self.normal = nrm / length
        self.velocity = np.asarray(self.velocity, dtype=float).reshape(3)
        if not (0.0 <= self.friction <= 10.0):
            raise SPHInputError(f"{self.name}.friction", self.friction, "[0, 10]")


def box_walls(lo, hi, friction: float = 0.15, top: bool = False) -> list[Wall]:
    """Walls on the faces of the box [lo, hi] (m): bottom, four sides, and the top if asked."""
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    walls = [Wall(lo, (0, 0, 1), friction, name="bottom"),
             Wall(lo, (1, 0, 0), friction, name="x-"), Wall(hi, (-1, 0, 0), friction, name="x+"),
             Wall(lo, (0, 1, 0), friction, name="y-"), Wall(hi, (0, -1, 0), friction, name="y+")]
    if top:
        walls.append(Wall(hi, (0, 0, -1), friction, name="top"))
    return walls


def pack(walls: list[Wall]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(points, normals, velocities, friction) arrays of a wall list."""
    if not walls:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
    return (np.array([w.point for w in walls]), np.array([w.normal for w in walls]),
            np.array([w.velocity for w in walls]), np.array([w.friction for w in walls]))


@njit(cache=True, parallel=True)
def wall_contacts(x, v, mass, dx0, mat, par, aw, wp, wn, wv, wmu, k_factor, zeta, eta, dt,
                  nchunk, acc, buf, radius_factor=1.0):
    """Add the ghost accelerations aw (n, nwall, 3) and the wall contact (penalty,
    friction) accelerations to acc; buf[c, w] = (force on wall (3) N, power into the
    particles W) summed over chunk c. The ghosts' normal push is the normal force
    of the friction law. radius_factor: the penalty's radius over the contact radius
    (CONSISTENT_RADIUS_FACTOR under the energy-consistent form)."""
    n = x.shape[0]
    nw = wp.shape[0]
    for c in prange(nchunk):
        lo, hi = chunk_bounds(n, nchunk, c)
        for w in range(nw):
            for k in range(4):
                buf[c, w, k] = 0.0
        for i in range(lo, hi):
            r = particle_radius(dx0[i]) * radius_factor
            m = mass[i]
            mid = mat[i]
            kc, cc = penalty_constants(k_factor, zeta, par[mid, P_K] + 4.0 / 3.0 * par[mid, P_G],
                                       dx0[i], m)
            for w in range(nw):
                g0 = m * aw[i, w, 0]
                g1 = m * aw[i, w, 1]
                g2 = m * aw[i, w, 2]
                fb = max(0.0, g0 * wn[w, 0] + g1 * wn[w, 1] + g2 * wn[w, 2])
                d = ((x[i, 0] - wp[w, 0]) * wn[w, 0] + (x[i, 1] - wp[w, 1]) * wn[w, 1]
                     + (x[i, 2] - wp[w, 2]) * wn[w, 2])
                f0, f1, f2, fn = contact_force(r - d, fb, wn[w, 0], wn[w, 1], wn[w, 2],
                                               v[i, 0] - wv[w, 0], v[i, 1] - wv[w, 1],
                                               v[i, 2] - wv[w, 2], kc, cc, wmu[w], m, dt, eta)
                f0 += g0
                f1 += g1
                f2 += g2
                acc[i, 0] += f0 / m
                acc[i, 1] += f1 / m
                acc[i, 2] += f2 / m
                buf[c, w, 0] -= f0
                buf[c, w, 1] -= f1
                buf[c, w, 2] -= f2
                buf[c, w, 3] += f0 * wv[w, 0] + f1 * wv[w, 1] + f2 * wv[w, 2]
