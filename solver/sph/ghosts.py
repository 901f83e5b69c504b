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
truncated. Under the energy-consistent momentum form (`select(edges=True)`) a
particle near two or three mutually perpendicular walls also gets the images
mirrored across each pair and across all three (an edge's and a corner's), which
complete the kernel there; a mirror of mirrors is an isometry Q (x) + b with Q
orthogonal and symmetric, so the ghost pairs stay symmetric (i sees j's image iff
j sees i's) and every image's force is its parent's velocity gradient's partner.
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
    #: the second and third walls of an edge's or a corner's image (-1: none)
    wall2: np.ndarray = None
    wall3: np.ndarray = None
    #: the energy-consistent form's rows (forces.consistent_rows), mirrored
    sbw: np.ndarray = None
    wv: np.ndarray = None

    @property
    def n(self) -> int:
        return self.parent.shape[0]

    @classmethod
    def select(cls, x: np.ndarray, wp: np.ndarray, wn: np.ndarray, reach: float,
               edges: bool = False) -> "Ghosts":
        """Ghosts of every particle closer than `reach` (m) to each wall plane; with
        `edges`, after those, the images across each pair and each triple of mutually
        perpendicular walls of the particles closer than `reach` to all of them."""
        parents, walls = [], []
        near = []
        for w in range(wp.shape[0]):
            d = (x - wp[w]) @ wn[w]
            rows = np.flatnonzero(d < reach)
            parents.append(rows)
            walls.append(np.full((rows.size, 3), -1, dtype=np.int64))
            walls[-1][:, 0] = w
            near.append(d < reach)
        if edges:
            for combo in _perpendicular_sets(wn):
                rows = np.flatnonzero(np.logical_and.reduce([near[w] for w in combo]))
                parents.append(rows)
                walls.append(np.full((rows.size, 3), -1, dtype=np.int64))
                walls[-1][:, : len(combo)] = combo
        parent = np.concatenate(parents) if parents else np.zeros(0, dtype=np.int64)
        wall = np.concatenate(walls) if walls else np.zeros((0, 3), dtype=np.int64)
        ng = parent.size
        return cls(parent=parent.astype(np.int64), wall=np.ascontiguousarray(wall[:, 0]),
                   x=np.zeros((ng, 3)),
                   v=np.zeros((ng, 3)), mass=np.zeros(ng), rho=np.ones(ng), h=np.ones(ng),
                   dx0=np.ones(ng), srho2=np.zeros((ng, 6)), rstress=np.zeros((ng, 6)),
                   has_r=np.zeros(ng, dtype=np.bool_), csound=np.zeros(ng),
                   wall2=np.ascontiguousarray(wall[:, 1]), wall3=np.ascontiguousarray(wall[:, 2]),
                   sbw=np.zeros((ng, 9)), wv=np.zeros(ng))


#: |n_a . n_b| below which two walls count as perpendicular (an edge or a corner).
PERPENDICULAR_TOL = 1e-9


def _perpendicular_sets(wn: np.ndarray) -> list[tuple]:
    """Index pairs, then triples, of mutually perpendicular walls (normals wn)."""
    nw = wn.shape[0]
    perp = np.abs(wn @ wn.T) < PERPENDICULAR_TOL
    pairs = [(a, b) for a in range(nw) for b in range(a + 1, nw) if perp[a, b]]
    triples = [(a, b, c) for a, b in pairs for c in range(b + 1, nw) if perp[a, c] and perp[b, c]]
    return pairs + triples


@njit(cache=True, parallel=True)
def mirror_kinematics(x, v, mass, rho, h, dx0, wp, wn, wv, parent, wall, xg, vg, mg, rhog, hg,
                      dxg, wall2, wall3):
    """Ghost positions, velocities and scalars from their parents (walls at wp, wn, wv);
    an edge's or a corner's image is mirrored again across wall2 and wall3 (>= 0)."""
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
        for w in (wall2[g], wall3[g]):
            if w < 0:
                continue
            n0, n1, n2 = wn[w, 0], wn[w, 1], wn[w, 2]
            d = ((xg[g, 0] - wp[w, 0]) * n0 + (xg[g, 1] - wp[w, 1]) * n1
                 + (xg[g, 2] - wp[w, 2]) * n2)
            un = ((vg[g, 0] - wv[w, 0]) * n0 + (vg[g, 1] - wv[w, 1]) * n1
                  + (vg[g, 2] - wv[w, 2]) * n2)
            for k in range(3):
                xg[g, k] -= 2.0 * d * wn[w, k]
                vg[g, k] -= 2.0 * un * wn[w, k]


@njit(cache=True, inline="always")
def _reflect_voigt(s, n0, n1, n2, out):
    """out = P s P, P = I - 2 n n (a reflection), for a Voigt tensor s; out may be s."""
    s0, s1, s2, s3, s4, s5 = s[0], s[1], s[2], s[3], s[4], s[5]
    # s . n
    t0 = s0 * n0 + s3 * n1 + s5 * n2
    t1 = s3 * n0 + s1 * n1 + s4 * n2
    t2 = s5 * n0 + s4 * n1 + s2 * n2
    nsn = t0 * n0 + t1 * n1 + t2 * n2
    # P s P = s - 2 (n t^T + t n^T) + 4 (n.s.n) n n^T
    out[0] = s0 - 4.0 * n0 * t0 + 4.0 * nsn * n0 * n0
    out[1] = s1 - 4.0 * n1 * t1 + 4.0 * nsn * n1 * n1
    out[2] = s2 - 4.0 * n2 * t2 + 4.0 * nsn * n2 * n2
    out[3] = s3 - 2.0 * (n0 * t1 + t0 * n1) + 4.0 * nsn * n0 * n1
    out[4] = s4 - 2.0 * (n1 * t2 + t1 * n2) + 4.0 * nsn * n1 * n2
    out[5] = s5 - 2.0 * (n2 * t0 + t2 * n0) + 4.0 * nsn * n2 * n0


@njit(cache=True, parallel=True)
def mirror_stress(srho2, rstress, has_r, csound, wn, parent, wall, sg, rg, hrg, cg, wall2, wall3):
    """Ghost stress / rho^2, artificial stress and sound speed from their parents; an
    edge's or a corner's image is mirrored again across wall2 and wall3 (>= 0)."""
    for g in prange(parent.shape[0]):
        p = parent[g]
        w = wall[g]
        _reflect_voigt(srho2[p], wn[w, 0], wn[w, 1], wn[w, 2], sg[g])
        _reflect_voigt(rstress[p], wn[w, 0], wn[w, 1], wn[w, 2], rg[g])
        for w2 in (wall2[g], wall3[g]):
            if w2 >= 0:
                _reflect_voigt(sg[g], wn[w2, 0], wn[w2, 1], wn[w2, 2], sg[g])
                _reflect_voigt(rg[g], wn[w2, 0], wn[w2, 1], wn[w2, 2], rg[g])
        hrg[g] = has_r[p]
        cg[g] = csound[p]


@njit(cache=True, inline="always")
def _reflect_full(a, n0, n1, n2):
    """a <- P a P in place, P = I - 2 n n, for a row-major 3 x 3 tensor a (9,)."""
    # t = a n, u = n^T a, s = n^T a n
    t0 = a[0] * n0 + a[1] * n1 + a[2] * n2
    t1 = a[3] * n0 + a[4] * n1 + a[5] * n2
    t2 = a[6] * n0 + a[7] * n1 + a[8] * n2
    u0 = n0 * a[0] + n1 * a[3] + n2 * a[6]
    u1 = n0 * a[1] + n1 * a[4] + n2 * a[7]
    u2 = n0 * a[2] + n1 * a[5] + n2 * a[8]
    s = t0 * n0 + t1 * n1 + t2 * n2
    n = (n0, n1, n2)
    t = (t0, t1, t2)
    u = (u0, u1, u2)
    for r in range(3):
        for c in range(3):
            a[3 * r + c] += -2.0 * (n[r] * u[c] + t[r] * n[c]) + 4.0 * s * n[r] * n[c]


@njit(cache=True, parallel=True)
def mirror_consistent(sbw, wv, wn, parent, wall, wall2, wall3, sbwg, wvg):
    """The energy-consistent form's ghost rows from their parents' (forces.consistent_rows):
    S = sigma B V / m mirrored as Q S Q (Q the image's reflections, each P = I - 2 n n:
    the stress and the moment matrix both mirror so), and V / m as it is."""
    for g in prange(parent.shape[0]):
        p = parent[g]
        for k in range(9):
            sbwg[g, k] = sbw[p, k]
        for w in (wall[g], wall2[g], wall3[g]):
            if w >= 0:
                _reflect_full(sbwg[g], wn[w, 0], wn[w, 1], wn[w, 2])
        wvg[g] = wv[p]
