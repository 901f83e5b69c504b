"""Mirror ghosts of the particles next to each rigid wall.

A wall truncates the kernel of the particles beside it, so a plain SPH sum
transmits too little traction there and the first particle layer is over-stressed
(a foam then crushes at the wall first). Each particle within the interaction
reach of a wall gets a ghost mirrored across the plane, with the mirrored
velocity relative to the wall (free slip: the normal part reverses, the
tangential part is kept) and the mirrored stress P sigma P, P = I - 2 n n.
For a lattice at half a spacing from the wall the ghosts continue it exactly.
Friction is not carried by the ghosts but by the wall's Coulomb law (walls.py),
with the ghosts' normal push as the normal force. Edges and corners get one
ghost per wall, not the doubly mirrored ones: the corner region stays slightly
truncated.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange


@dataclass
class Ghosts:
    """Ghost rows: parent particle row and wall index, plus their mirrored fields."""

    parent: np.ndarray
    wall: np.ndarray
    x: np.ndarray
    v: np.ndarray
    mass: np.ndarray
    rho: np.ndarray
    h: np.ndarray
    dx0: np.ndarray
    srho2: np.ndarray
    rstress: np.ndarray
    has_r: np.ndarray
    csound: np.ndarray

    @property
    def n(self) -> int:
        return self.parent.shape[0]

    @classmethod
    def select(cls, x: np.ndarray, wp: np.ndarray, wn: np.ndarray, reach: float) -> "Ghosts":
        """Ghosts of every particle closer than `reach` (m) to each wall plane."""
        parents, walls = [], []
        for w in range(wp.shape[0]):
            d = (x - wp[w]) @ wn[w]
            rows = np.flatnonzero(d < reach)
            parents.append(rows)
            walls.append(np.full(rows.size, w, dtype=np.int64))
        parent = np.concatenate(parents) if parents else np.zeros(0, dtype=np.int64)
        wall = np.concatenate(walls) if walls else np.zeros(0, dtype=np.int64)
        ng = parent.size
        return cls(parent=parent.astype(np.int64), wall=wall, x=np.zeros((ng, 3)),
                   v=np.zeros((ng, 3)), mass=np.zeros(ng), rho=np.ones(ng), h=np.ones(ng),
                   dx0=np.ones(ng), srho2=np.zeros((ng, 6)), rstress=np.zeros((ng, 6)),
                   has_r=np.zeros(ng, dtype=np.bool_), csound=np.zeros(ng))


@njit(cache=True, parallel=True)
def mirror_kinematics(x, v, mass, rho, h, dx0, wp, wn, wv, parent, wall, xg, vg, mg, rhog, hg,
                      dxg):
    """Ghost positions, velocities and scalars from their parents (walls at wp, wn, wv)."""
    for g in prange(parent.shape[0]):
        p = parent[g]
        w = wall[g]
        n0, n1, n2 = wn[w, 0], wn[w, 1], wn[w, 2]
        d = (x[p, 0] - wp[w, 0]) * n0 + (x[p, 1] - wp[w, 1]) * n1 + (x[p, 2] - wp[w, 2]) * n2
        un = (v[p, 0] - wv[w, 0]) * n0 + (v[p, 1] - wv[w, 1]) * n1 + (v[p, 2] - wv[w, 2]) * n2
        xg[g, 0] = x[p, 0] - 2.0 * d * n0
        xg[g, 1] = x[p, 1] - 2.0 * d * n1
        xg[g, 2] = x[p, 2] - 2.0 * d * n2
        vg[g, 0] = v[p, 0] - 2.0 * un * n0
        vg[g, 1] = v[p, 1] - 2.0 * un * n1
        vg[g, 2] = v[p, 2] - 2.0 * un * n2
        mg[g] = mass[p]
        rhog[g] = rho[p]
        hg[g] = h[p]
        dxg[g] = dx0[p]


@njit(cache=True, inline="always")
def _reflect_voigt(s, n0, n1, n2, out):
    """out = P s P, P = I - 2 n n (a reflection), for a Voigt tensor s."""
    # s . n
    t0 = s[0] * n0 + s[3] * n1 + s[5] * n2
    t1 = s[3] * n0 + s[1] * n1 + s[4] * n2
    t2 = s[5] * n0 + s[4] * n1 + s[2] * n2
    nsn = t0 * n0 + t1 * n1 + t2 * n2
    # P s P = s - 2 (n t^T + t n^T) + 4 (n.s.n) n n^T
    out[0] = s[0] - 4.0 * n0 * t0 + 4.0 * nsn * n0 * n0
    out[1] = s[1] - 4.0 * n1 * t1 + 4.0 * nsn * n1 * n1
    out[2] = s[2] - 4.0 * n2 * t2 + 4.0 * nsn * n2 * n2
    out[3] = s[3] - 2.0 * (n0 * t1 + t0 * n1) + 4.0 * nsn * n0 * n1
    out[4] = s[4] - 2.0 * (n1 * t2 + t1 * n2) + 4.0 * nsn * n1 * n2
    out[5] = s[5] - 2.0 * (n2 * t0 + t2 * n0) + 4.0 * nsn * n2 * n0


@njit(cache=True, parallel=True)
def mirror_stress(srho2, rstress, has_r, csound, wn, parent, wall, sg, rg, hrg, cg):
    """Ghost stress / rho^2, artificial stress and sound speed from their parents."""
    for g in prange(parent.shape[0]):
        p = parent[g]
        w = wall[g]
        _reflect_voigt(srho2[p], wn[w, 0], wn[w, 1], wn[w, 2], sg[g])
        _reflect_voigt(rstress[p], wn[w, 0], wn[w, 1], wn[w, 2], rg[g])
        hrg[g] = has_r[p]
        cg[g] = csound[p]
