"""A static re-solve of the SPH specimen: the equilibrium residual and a Newton-Krylov solve.

The rig's re-solve (specimen.py `SphFoam._equilibrate`) reaches the foam's equilibrium
at a new cage pose by damped explicit steps: at least one P-wave transit (~140 steps
at 32 per edge) and ~200 in practice. This module is the prototype of the other
route: solve the static equations r(u) = 0 for the foam particles' displacement u
from the committed state, each residual evaluation costing about one explicit step.

The residual (`StaticResidual`): from the committed state (positions x0, stress,
material state, density and h of the Simulation, its velocities taken as zero),
for a trial displacement u (n x 3, m) with the cage at the target pose and the walls
fixed, one backward-Euler increment of the material:
 1. the gradient of u at x0 (the explicit velocity-gradient pass with u in place of v
    and dt = 1, wall ghosts mirroring u: free slip, as in the explicit step), so the
    stress update, Jaumann rotation and continuity (rho exp(-tr D)) take the whole
    increment at once, through the same `update_particles`, with the plasticity's
    return on the increment;
 2. the internal forces at x0 + u (`accelerations` and the ghosts' pass at x0 + u,
    with the updated stress, density and h), the artificial stress included (it is
    part of the explicit equilibrium: leaving it out would move the answer), no
    artificial viscosity and no damping (v = 0 at equilibrium);
 3. the contact forces at x0 + u (the same penalty law, no contact damping), with
    friction as a choice (`friction`): "stick" a stick/slip return on the increment,
    |F_t| = min(mu F_n, k_t |slip|) against the increment's slip (k_t the normal
    penalty stiffness), which starts from zero tangential force; "none" no friction
    in the residual. The explicit friction law is a regularised *kinetic* one
    (contact.py: |F_t| = min(mu F_n, eta m |v_t| / dt)): it is zero at rest, so the
    explicit hold's equilibrium is the frictionless one reached through a slow creep,
    and neither choice is exactly the explicit answer; the benchmark measures both.
r(u) = the net force on each particle (N). Evaluations write into scratch arrays only:
the Simulation's state changes only in `commit`.

The solve (`newton_krylov`): inexact Newton on r(u) = 0, GMRES on J du = -r with
J v = (r(u + e v) - r(u)) / e (one residual evaluation per Krylov iteration; the
difference quotients hold the base point's contact set: a semi-smooth Newton step, as
every particle next to a wall sits on the penalty's kink), a pseudo-transient shift
and caps on the steps against the SPH's near-zero-energy modes, right
preconditioned optionally by `pair_stiffness`: the linear-elastic Navier operator
mu lap u + (lambda + mu) grad div u in its one-hop SPH pair form (the second-derivative
sums of Espanol & Revenga 2003), the wall ghosts as mirrored pairs and the contacts as
penalty springs, assembled with scipy.sparse and factorised once (splu).
A prototype: the measurements and what it lacks are in README.md ("A static
re-solve") and benchmarks/sph_static_resolve.py; the rig's re-solve does not use it.

SI throughout: m, N, Pa; poses (x, y, z m, rotation vector rad) of the cage origin.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numba import njit, prange

from solver.materials.layout import P_G, P_K

from . import bodies as bodies_mod
from . import walls as walls_mod
from .bodies import rotation_exp, rotation_log
from .contact import particle_radius
from .errors import SPHInputError
from .forces import (NVG, accelerations, finish_gradient, ghost_accelerations, gradient_pairs,
                     gradient_sums, spacing)
from .ghosts import mirror_kinematics, mirror_stress
from .kernel import dw_dr_over_r_inv
from .reduce import NCHUNK
from .shapes import shape_sdf
from .stress import update_particles

FRICTIONS = ("stick", "none")



@njit(cache=True, parallel=True)
def frictionless_contacts(x, kc, rad, wp, wn, bkind, bpar, bpos, brot, freeze, active, out,
                          wrench):
    """The contact law's normal penalty k g (N; contact.py, without its damping and
    friction) of the walls (wp, wn) and the cage (one body) on the particles at x,
    added to out (n, 3); wrench (n, 6): each particle's force on the cage and its moment
    about the cage origin. active (n, nwall + 1): the contacts with g > 0, written
    unless `freeze`, in which case the given set acts, with its k g of either sign:
    the linearisation a semi-smooth Newton step needs. Every particle next to a wall
    starts on the penalty's kink (the lattice sits half a spacing from the walls)."""
    nw = wp.shape[0]
    for i in prange(x.shape[0]):
        for k in range(6):
            wrench[i, k] = 0.0
        for w in range(nw):
            g = rad[i] - ((x[i, 0] - wp[w, 0]) * wn[w, 0] + (x[i, 1] - wp[w, 1]) * wn[w, 1]
                          + (x[i, 2] - wp[w, 2]) * wn[w, 2])
            if not freeze:
                active[i, w] = g > 0.0
            if active[i, w]:
                for k in range(3):
                    out[i, k] += kc[i] * g * wn[w, k]
        d0 = x[i, 0] - bpos[0]
        d1 = x[i, 1] - bpos[1]
        d2 = x[i, 2] - bpos[2]
        if not freeze:
            active[i, nw] = False
            if d0 * d0 + d1 * d1 + d2 * d2 > (bpar[7] + rad[i]) ** 2:
                continue
        elif not active[i, nw]:
            continue
        p0 = brot[0, 0] * d0 + brot[1, 0] * d1 + brot[2, 0] * d2
        p1 = brot[0, 1] * d0 + brot[1, 1] * d1 + brot[2, 1] * d2
        p2 = brot[0, 2] * d0 + brot[1, 2] * d1 + brot[2, 2] * d2
        phi, m0, m1, m2 = shape_sdf(bkind, bpar, p0, p1, p2)
        g = rad[i] - phi
        if not freeze:
            active[i, nw] = g > 0.0
            if g <= 0.0:
                continue
        n0 = brot[0, 0] * m0 + brot[0, 1] * m1 + brot[0, 2] * m2
        n1 = brot[1, 0] * m0 + brot[1, 1] * m1 + brot[1, 2] * m2
        n2 = brot[2, 0] * m0 + brot[2, 1] * m1 + brot[2, 2] * m2
        f0, f1, f2 = kc[i] * g * n0, kc[i] * g * n1, kc[i] * g * n2
        out[i, 0] += f0
        out[i, 1] += f1
        out[i, 2] += f2
        wrench[i, 0] = -f0
        wrench[i, 1] = -f1
        wrench[i, 2] = -f2
        wrench[i, 3] = -(d1 * f2 - d2 * f1)
        wrench[i, 4] = -(d2 * f0 - d0 * f2)
        wrench[i, 5] = -(d0 * f1 - d1 * f0)

class StaticResidual:
    """r(u) (N, n x 3) of the Simulation `sim`'s committed state with its rigid body
    `body` (the cage, a prescribed body) at `target` (pose, m and rad). See the module
    docstring. The neighbour list and the wall ghosts are rebuilt at x0 once (this
    reorders the Simulation's rows, not their values); a trial u must stay within the
    list's skin (`check`)."""

    def __init__(self, sim, body, target, friction: str = "none"):
        if friction not in FRICTIONS:
            raise SPHInputError("static.friction", friction, " | ".join(FRICTIONS))
        if sim.num.consistent_form:
            # its pair force needs the per-particle rows of forces.consistent_rows, which
            # this residual does not build: refuse rather than solve another model
            raise SPHInputError("momentum_form", sim.num.momentum_form,
                                "mass | volume (the static residual has no consistent form)")
        self.sim = sim
        self.body = body
        self.friction = friction
        sim._rebuild()
        p = sim.p
        self.n = p.n
        self.x0 = p.x.copy()
        self.from_pose = np.concatenate([body.position, rotation_log(body.rotation)])
        self.target = np.asarray(target, dtype=float).copy()
        self.nl = sim.nl
        self.ghosts = sim.ghosts
        self.evaluations = 0
        self.eval_s = 0.0
        par = sim.table.par[p.mat]
        pmod = par[:, P_K] + 4.0 / 3.0 * par[:, P_G]
        num = sim.num
        # the friction law's regularisation eta m |slip| / dt with dt = 1 s is k_t |slip|
        # for the mass m = k_t / eta: the contact kernels are called with that mass
        self.kc = kc = num.contact_stiffness_factor * pmod * p.dx0
        eta = num.friction_stop_fraction
        self.m_contact = kc / eta if eta > 0.0 else np.ones(self.n)
        self._zeros = np.zeros((self.n, 3))
        wp, wn, _, wmu = sim._packed_walls
        self._wp, self._wn = wp, wn
        self._wv = np.zeros_like(wp)
        self._wmu = wmu if friction == "stick" else np.zeros_like(wmu)
        self._bmu = 0.0 if friction == "none" else float(body.friction)
        self.last = None

    # -- the residual ---------------------------------------------------------
    def check(self, u: np.ndarray) -> None:
        """Refuse a trial displacement the neighbour list built at x0 cannot cover."""
        umax = float(np.sqrt((u * u).sum(axis=1).max())) if u.size else 0.0
        if not 2.0 * umax <= self.nl.skin:
            raise SPHInputError("static trial displacement", umax,
                                f"<= {0.5 * self.nl.skin:g} m (half the neighbour skin)")

    def __call__(self, u: np.ndarray, active=None) -> np.ndarray:
        return self.evaluate(u, active)[0]

    def evaluate(self, u: np.ndarray, active: np.ndarray | None = None):
        """(r (n, 3) N, scratch state dict) for the trial displacement u (n, 3) m;
        `active` (friction "none"): the contact set to hold (`frictionless_contacts`),
        None: the contacts of x0 + u."""
        t0 = time.perf_counter()
        u = np.ascontiguousarray(u, dtype=float).reshape(self.n, 3)
        self.check(u)
        sim, p, t, g, num = self.sim, self.sim.p, self.sim.table, self.ghosts, self.sim.num
        x0 = self.x0
        wp, wn, wv = self._wp, self._wn, self._wv
        # 1. the increment's displacement gradient at x0 (u as the velocity, dt = 1)
        gsum = np.empty((self.n, NVG))
        H = np.empty((self.n, 9))
        gradient_pairs(x0, u, p.h, p.mass / p.rho, self.nl, gsum)
        if g.n:
            mirror_kinematics(x0, u, p.mass, p.rho, p.h, p.dx0, wp, wn, wv, g.parent, g.wall,
                              g.x, g.v, g.mass, g.rho, g.h, g.dx0, g.wall2, g.wall3)
            gradient_sums(x0, u, p.h, g.x, g.v, g.mass / g.rho, g.h, sim.ghost_rows, sim.gstart,
                          sim.gindex, False, gsum)
        finish_gradient(gsum, num.kernel_correction, H)
        # the material's increment into scratch copies of the committed state
        rho, h, sig, state, eint = p.rho.copy(), p.h.copy(), p.sig.copy(), p.state.copy(), \
            p.eint.copy()
        srho2 = np.empty((self.n, 6))
        rstress = np.zeros((self.n, 6))
        has_r = np.zeros(self.n, dtype=np.bool_)
        csound = np.empty(self.n)
        bad = np.full(NCHUNK, -1, dtype=np.int64)
        update_particles(H, 1.0, rho, p.rho0, p.h0, h, p.mass, sig, state, p.mat, eint, t.kinds,
                         t.par, t.ceps, t.csig, t.cn, num.artificial_stress,
                         num.max_density_ratio, srho2, rstress, has_r, csound, NCHUNK, bad)
        # 2. internal forces at x0 + u: no viscosity (alpha = beta = 0), v = 0
        x = x0 + u
        acc = np.empty((self.n, 3))
        accelerations(x, self._zeros, p.mass, rho, h, spacing(p.dx0, h, p.h0), srho2, rstress,
                      has_r, csound, self.nl, 0.0, 0.0, num.artificial_stress_exponent, acc,
                      num.volume_form)
        r = acc * p.mass[:, None]
        # 3. contacts at x0 + u: the ghosts' stress push, then the penalty (and friction)
        gs = (np.empty((g.n, 6)), np.empty((g.n, 6)), np.empty(g.n, dtype=np.bool_),
              np.empty(g.n))
        aw = np.zeros((self.n, len(sim.walls), 3))
        if g.n:
            mirror_kinematics(x, self._zeros, p.mass, rho, h, p.dx0, wp, wn, wv, g.parent,
                              g.wall, g.x, g.v, g.mass, g.rho, g.h, g.dx0, g.wall2, g.wall3)
            mirror_stress(srho2, rstress, has_r, csound, wn, g.parent, g.wall, *gs, g.wall2,
                          g.wall3)
            ghost_accelerations(x, self._zeros, p.mass, rho, h, srho2, csound, g.x, g.v,
                                g.mass, g.rho, g.h, gs[0], gs[3], g.wall, sim.ghost_rows,
                                sim.gstart, sim.gindex, 0.0, 0.0, num.volume_form, aw)
        kinds, bpar, pos, rot, vel, om, mu = self._cage_packed()
        if self.friction == "none":
            r += (aw * p.mass[:, None, None]).sum(axis=1)
            freeze = active is not None
            act = active if freeze else np.zeros((self.n, len(sim.walls) + 1), dtype=np.bool_)
            per = np.empty((self.n, 6))
            frictionless_contacts(x, self.kc, particle_radius(p.dx0), wp, wn, int(kinds[0]),
                                  bpar[0], pos[0], rot[0], freeze, act, r, per)
            contact = np.concatenate([per.sum(axis=0), [0.0, 0.0]])
        else:
            act = None
            m_c = self.m_contact
            acc_c = np.zeros((self.n, 3))
            # the wall kernel takes the ghost force as mass x aw: rescale to its mass
            aw *= (p.mass / m_c)[:, None, None]
            wbuf = np.zeros((NCHUNK, len(sim.walls), 4))
            walls_mod.wall_contacts(x, u, m_c, p.dx0, p.mat, t.par, aw, wp, wn, wv, self._wmu,
                                    num.contact_stiffness_factor, 0.0,
                                    num.friction_stop_fraction, 1.0, NCHUNK, acc_c, wbuf)
            bbuf = np.zeros((NCHUNK, 1, bodies_mod.NSUM))
            bodies_mod.body_contacts(x, u, m_c, p.dx0, p.mat, t.par, kinds, bpar, pos, rot, vel,
                                     om, mu, num.contact_stiffness_factor, 0.0,
                                     num.friction_stop_fraction, 1.0, NCHUNK, acc_c, bbuf)
            r += acc_c * m_c[:, None]
            contact = bbuf.sum(axis=0)[0]
        self.evaluations += 1
        self.eval_s += time.perf_counter() - t0
        scratch = {"x": x, "rho": rho, "h": h, "sig": sig, "state": state, "eint": eint,
                   "contact": contact, "active": act, "failed_rows": int((bad >= 0).sum())}
        self.last = scratch
        return r, scratch

    def _cage_packed(self):
        """The cage at the target pose; its 'velocity' the increment's rigid motion
        (dt = 1), so the friction law sees the slip over the increment."""
        b = self.body
        pos = self.target[:3].reshape(1, 3).copy()
        rot = rotation_exp(self.target[3:]).reshape(1, 3, 3)
        dpos = (self.target[:3] - self.from_pose[:3]).reshape(1, 3)
        drot = rotation_log(rot[0] @ rotation_exp(self.from_pose[3:]).T).reshape(1, 3)
        return (np.array([b.shape], dtype=np.int64), b.par.reshape(1, -1), pos, rot, dpos, drot,
                np.array([self._bmu]))

    def cage_travel_m(self) -> float:
        """The largest displacement (m) of a cage point from the committed pose to the
        target: the origin's plus the rotation times the cage's bounding radius."""
        d = self.target - self.from_pose
        return float(np.linalg.norm(d[:3]) + np.linalg.norm(d[3:]) * self.body.par[7])

    def wrench(self, scratch) -> np.ndarray:
        """Contact wrench of the particles on the cage (N, N m) about its origin at the
        target pose (body.wrench_about(body.position)'s convention)."""
        return scratch["contact"][:6].copy()

    def commit(self, u: np.ndarray, scratch=None) -> None:
        """Write the state at displacement u into the Simulation (positions, stress,
        material state, density, h, internal work; velocities zero) and put the cage at
        the target pose, at rest."""
        if scratch is None:
            _, scratch = self.evaluate(u)
        sim, p, b = self.sim, self.sim.p, self.body
        p.x[:] = scratch["x"]
        p.v[:] = 0.0
        for k in ("rho", "h", "sig", "state", "eint"):
            getattr(p, k)[:] = scratch[k]
        b.position = self.target[:3].copy()
        b.rotation = rotation_exp(self.target[3:])
        b.velocity = np.zeros(3)
        b.omega = np.zeros(3)
        sim.csound = sim._sound_speed()
        sim.kinetic_j = 0.0
        sim._rebuild()
        sim._checkpoint()


# -- the preconditioner -------------------------------------------------------
@njit(cache=True, inline="always")
def _block(r0, r1, r2, hi, hj, vi, vj, lam, mu, out, k):
    """out[k] (9, row-major) = the 3 x 3 pair stiffness (N/m) -V_i V_j F M of one pair
    r = x_i - x_j: M = (6 mu + 4 lam) e e^T + b (I - e e^T), e = r / |r|,
    F = (dW/dr)/r < 0, b = max(mu - lam, mu / 2) (SPD: the Navier form's transverse
    mu - lam is negative above Poisson 0.25)."""
    rr = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    inv_h = 2.0 / (hi + hj)
    f = dw_dr_over_r_inv(rr * inv_h, inv_h)
    a = 6.0 * mu + 4.0 * lam
    b = max(mu - lam, 0.5 * mu)
    s = -vi * vj * f
    if rr > 0.0:
        e0, e1, e2 = r0 / rr, r1 / rr, r2 / rr
    else:
        e0, e1, e2 = 0.0, 0.0, 1.0
    e = (e0, e1, e2)
    for p in range(3):
        for q in range(3):
            out[k, 3 * p + q] = s * ((a - b) * e[p] * e[q] + (b if p == q else 0.0))


@njit(cache=True, parallel=True)
def _pair_blocks(x, h, vol, start, index, lam, mu, out):
    """`_block` of every pair of the half list (start, index) into out (pairs, 9)."""
    for i in prange(x.shape[0]):
        for k in range(start[i], start[i + 1]):
            j = index[k]
            _block(x[i, 0] - x[j, 0], x[i, 1] - x[j, 1], x[i, 2] - x[j, 2], h[i], h[j], vol[i],
                   vol[j], 0.5 * (lam[i] + lam[j]), 0.5 * (mu[i] + mu[j]), out, k)


@njit(cache=True, parallel=True)
def _ghost_blocks(xi, xg, hi, hg, vi, vg, lam, mu, out):
    """`_block` of the pairs (particle xi[k], ghost xg[k]) into out (k, 9)."""
    for k in prange(xi.shape[0]):
        _block(xi[k, 0] - xg[k, 0], xi[k, 1] - xg[k, 1], xi[k, 2] - xg[k, 2], hi[k], hg[k],
               vi[k], vg[k], lam[k], mu[k], out, k)


def _lame(sim):
    par = sim.table.par[sim.p.mat]
    g = par[:, P_G]
    return par[:, P_K] - 2.0 / 3.0 * g, g


def pair_stiffness(res: StaticResidual) -> sp.csc_matrix:
    """An SPD approximation K (N/m, 3n x 3n) of -dr/du at the committed state: the
    one-hop linear-elastic pair stiffness (module docstring) over the half list, the
    wall ghosts as mirrored pairs (a ghost of p moves as (I - 2 n n) u_p), the walls'
    and cage's penalty springs k n n on every particle within reach (the friction's
    k_t on the tangential directions with "stick")."""
    sim, p = res.sim, res.sim.p
    n = res.n
    lam, mu = _lame(sim)
    vol = p.mass / p.rho
    nl = res.nl
    npair = nl.index.size
    blocks = np.empty((npair, 9))
    _pair_blocks(res.x0, p.h, vol, nl.start, nl.index.astype(np.int64), lam, mu, blocks)
    ii = np.repeat(np.arange(n), np.diff(nl.start))
    jj = nl.index.astype(np.int64)
    rows, cols, vals = [], [], []

    def add(bi, bj, bl):
        """Add the 3 x 3 blocks bl (m, 9) at block rows bi, cols bj."""
        r = (3 * bi[:, None] + np.repeat(np.arange(3), 3)[None, :]).ravel()
        c = (3 * bj[:, None] + np.tile(np.arange(3), 3)[None, :]).ravel()
        rows.append(r)
        cols.append(c)
        vals.append(bl.ravel())

    add(ii, ii, blocks)
    add(jj, jj, blocks)
    add(ii, jj, -blocks)
    add(jj, ii, -blocks)
    # wall ghosts: the pair (i, ghost of q across wall w) pulls u_i towards R u_q
    g = res.ghosts
    if g.n:
        gi = np.repeat(np.arange(n), np.diff(sim.gstart))
        gk = sim.gindex.astype(np.int64)
        q = g.parent[gk]
        wn = res._wn[g.wall[gk]]
        xg = res.x0[q] - 2.0 * ((res.x0[q] - res._wp[g.wall[gk]]) * wn).sum(axis=1)[:, None] * wn
        gb = np.empty((gk.size, 9))
        _ghost_blocks(res.x0[gi], xg, p.h[gi], p.h[q], vol[gi], vol[q], 0.5 * (lam[gi] + lam[q]),
                      0.5 * (mu[gi] + mu[q]), gb)
        refl = np.eye(3)[None] - 2.0 * wn[:, :, None] * wn[:, None, :]
        add(gi, gi, gb)
        add(gi, q, -(gb.reshape(-1, 3, 3) @ refl).reshape(-1, 9))
    # penalty springs of the walls and the cage on the particles in reach
    kc = sim.num.contact_stiffness_factor * (lam + 2.0 * mu) * p.dx0
    rad = particle_radius(p.dx0)
    kt = kc if res.friction == "stick" else 0.0 * kc
    for w in range(res._wp.shape[0]):
        d = (res.x0 - res._wp[w]) @ res._wn[w]
        on = np.flatnonzero(d < 1.5 * rad)
        nn = np.outer(res._wn[w], res._wn[w])
        bl = kc[on, None, None] * nn[None] + kt[on, None, None] * (np.eye(3) - nn)[None]
        add(on, on, bl.reshape(-1, 9))
    nrm, on = _cage_normals(res)
    nn = nrm[:, :, None] * nrm[:, None, :]
    bl = kc[on, None, None] * nn + kt[on, None, None] * (np.eye(3)[None] - nn)
    add(on, on, bl.reshape(-1, 9))
    K = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(3 * n, 3 * n)).tocsc()
    return (0.5 * (K + K.T)).tocsc()


def _cage_normals(res: StaticResidual):
    """(outward normals (k, 3), rows (k,)) of the particles within 1.5 contact radii of
    the cage at the target pose."""
    b, p = res.body, res.sim.p
    pos = res.target[:3]
    rot = rotation_exp(res.target[3:])
    loc = (res.x0 - pos) @ rot
    rad = particle_radius(p.dx0)
    rows, nrm = [], []
    for i in range(res.n):
        phi, m0, m1, m2 = shape_sdf(b.shape, b.par, loc[i, 0], loc[i, 1], loc[i, 2])
        if phi < 1.5 * rad[i]:
            rows.append(i)
            nrm.append(rot @ np.array([m0, m1, m2]))
    if not rows:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    return np.array(nrm), np.array(rows, dtype=np.int64)


def hold_windows(foam, windows: int) -> np.ndarray:
    """The explicit reference a static answer is checked against: `windows` more
    half-transit window means (rows of Fx, Fy, Fz N, Mx, My, Mz N m) of the SphFoam
    `foam`'s cage wrench with the cage held where it is, at the hold's damping (the
    rig's settle test stops after 2-8 such windows)."""
    sim = foam.sim
    sim.damping_per_s = foam.hold_damping_per_s
    win = foam.options.settle_window_transits * foam.transit_s
    try:
        return np.array([foam._window_mean(win)[0] for _ in range(windows)])
    finally:
        sim.damping_per_s = foam.move_damping_per_s


# -- the solve ------------------------------------------------------------------
@dataclass
class SolveResult:
    """A static re-solve: displacement u (n x 3, m), cage wrench (N, N m), counts."""

    u: np.ndarray
    wrench: np.ndarray
    converged: bool
    newton: int
    krylov: int
    evaluations: int
    residual_n: float
    wall_s: float
    factor_s: float = 0.0
    history: list = field(default_factory=list)


def newton_krylov(res: StaticResidual, precondition: bool = True, rtol: float = 2e-3,
                  force_scale_n: float | None = None, max_newton: int = 12,
                  max_krylov: int = 200, eta_max: float = 0.1, fd_rel: float = 1e-6,
                  shift: float = 0.1, max_step_factor: float = 2.0,
                  u0: np.ndarray | None = None) -> SolveResult:
    """Solve r(u) = 0 by Jacobian-free Newton-Krylov: converged when |r|_2 <=
    rtol x force_scale_n (default: the cage's |F| at the current iterate, at least
    50 N, the specimen's jump_floor_n; the first evaluation's is the cage pushed into
    the foam at rest, many times the answer). GMRES's tolerance follows Eisenstat-Walker
    (choice 2, capped at eta_max); a Newton step moves no particle more than
    max_step_factor x the cage's largest point travel (`cage_travel_m`, + 1e-3 dx0),
    and no iterate moves one more than 1.5 times that;
    J v by a forward difference with step
    fd_rel x (|u| + dx0) / |v|. With `precondition`, GMRES is right-preconditioned by
    -K^-1 (`pair_stiffness`, splu once)."""
    t0 = time.perf_counter()
    n3 = 3 * res.n
    u = np.zeros(n3) if u0 is None else np.asarray(u0, dtype=float).ravel().copy()
    e0 = res.evaluations
    r, sc = res.evaluate(u)
    r = r.ravel()

    def tolerance(sc):
        return rtol * (force_scale_n or max(50.0, float(np.linalg.norm(sc["contact"][:3]))))

    tol = tolerance(sc)
    factor_s = 0.0
    apply_m = None
    K = pair_stiffness(res) if (precondition or shift > 0.0) else None
    rn_first = None
    if precondition:
        tf = time.perf_counter()
        lu = spla.splu(K, permc_spec="MMD_AT_PLUS_A")
        factor_s = time.perf_counter() - tf
        apply_m = lambda v: -lu.solve(v)       # noqa: E731  (J ~ -K)
    dx0 = float(res.sim.p.dx0.min())
    cap = max_step_factor * res.cage_travel_m() + 1e-3 * dx0
    # and no iterate further than this from x0 (nor past 0.45 of the skin, where the
    # difference quotients' trial points would leave the neighbour list)
    u_cap = min(1.5 * cap, 0.45 * res.nl.skin)
    krylov = 0
    hist = []
    rn = float(np.linalg.norm(r))
    rn_prev = None
    eta = eta_max
    k = 0
    for k in range(1, max_newton + 1):
        hist.append({"newton": k - 1, "residual_n": rn, "evaluations": res.evaluations - e0,
                     "fz_n": float(sc["contact"][2])})
        if rn <= tol:
            k -= 1
            break
        if rn_prev is not None:
            eta = min(eta_max, 0.9 * (rn / rn_prev) ** 2)
            eta = max(eta, tol / rn * 0.5)
        base_r = r
        base_u = u
        # semi-smooth Newton: the directional derivatives hold the contact set of u
        active = sc["active"]
        rn_first = rn_first or rn
        # pseudo-transient continuation (switched evolution relaxation): J - lam K, the
        # shift lam falling with the residual, keeps the steps out of the SPH's
        # near-zero-energy modes, which K (a pair Laplacian) sees and J does not
        lam = shift * rn / rn_first

        def jv(v, base_u=base_u, base_r=base_r, lam=lam):
            nv = float(np.linalg.norm(v))
            if nv == 0.0:
                return np.zeros_like(v)
            eps = fd_rel * (float(np.linalg.norm(base_u)) + dx0 * math.sqrt(n3)) / nv
            out = (res(base_u + eps * v, active).ravel() - base_r) / eps
            return out - lam * (K @ v) if lam > 0.0 else out

        it = [0]

        def count(_):
            it[0] += 1

        if apply_m is not None:
            # right preconditioning: solve (J M) y = -r, du = M y
            op = spla.LinearOperator((n3, n3), matvec=lambda y: jv(apply_m(y)))
        else:
            op = spla.LinearOperator((n3, n3), matvec=jv)
        y, info = spla.gmres(op, -base_r, rtol=eta, atol=0.0, restart=min(max_krylov, 60),
                             maxiter=max(1, max_krylov // 60), callback=count,
                             callback_type="pr_norm")
        krylov += it[0]
        du = apply_m(y) if apply_m is not None else y
        # no particle goes further than the cap: a step beyond it is a near-zero-energy
        # mode GMRES amplified, not the foam's answer
        big = float(np.sqrt((du.reshape(-1, 3) ** 2).sum(axis=1).max()))
        if big > cap:
            du = du * (cap / big)
        # a backtracking line search on |r| (the crushing foam's return is not smooth)
        step = 1.0
        r_t = None
        for _ in range(8):
            trial = base_u + step * du
            if float(np.abs(trial).max()) > u_cap:
                step *= 0.5
                continue
            try:
                r_t, sc_t = res.evaluate(trial)
            except SPHInputError:      # past the neighbour list's skin
                step *= 0.5
                continue
            rn_t = float(np.linalg.norm(r_t))
            if rn_t < rn or step < 0.2:
                break
            step *= 0.5
        if r_t is None:
            break
        u, r, sc = trial, r_t.ravel(), sc_t
        rn_prev, rn = rn, rn_t
        tol = tolerance(sc)
    else:
        hist.append({"newton": k, "residual_n": rn, "evaluations": res.evaluations - e0,
                     "fz_n": float(sc["contact"][2])})
    return SolveResult(u.reshape(res.n, 3), res.wrench(sc), rn <= tol, k, krylov,
                       res.evaluations - e0, rn, time.perf_counter() - t0, factor_s, hist)
