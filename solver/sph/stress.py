"""Per-particle update after the velocity-gradient pass: density, smoothing length,
objective stress update through the material library, artificial stress, sound speed.

Objectivity: the stress is first rotated by the Hughes-Winget increment
Q = (I - W dt/2)^-1 (I + W dt/2), W the spin (skew part of L), which integrates the
Jaumann rate and is exactly orthogonal, so a rigid rotation keeps the stress
magnitude to round-off; then `update_point` applies the small-strain increment
D dt (tensorial Voigt) in the rotated frame.
Failure option (crushable foam with a `failure` criterion, solver/materials/failure.py;
off where P_FT <= 0): after the update, a particle whose stress reaches the tension
cut-off, or the Mohr-Coulomb shear line while a principal stress is tensile, is flagged failed (state S_FAILED = 1, for
good); from then on it carries no tension, its pressure p following the foam's own
response to the volumetric part of its strain increments, and a friction-like
deviatoric stress: the old deviator plus 2 G times the deviatoric strain increment,
scaled back onto sqrt(J2) <= mu p (P_FMU; a cohesionless Drucker-Prager cone,
radial return; mu = 0: compression only). A failed
particle that opens (tensile mean strain) carries nothing and starts from zero
pressure when it closes again: the crack's opening is not remembered.
Density follows the continuity equation exactly for a constant rate,
rho <- rho exp(-tr D dt), and h = h0 (rho0 / rho)^(1/3) keeps the neighbour count
constant as a foam crushes.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from solver.materials.kernels import update_point
from solver.materials.layout import (P_FMU, P_FS, P_FSIN, P_FT, P_G, P_K, S_FAILED,
                                     ST_NOT_CONVERGED)

from .reduce import chunk_bounds

#: Tension (relative to the P-wave modulus) below which no artificial stress is made:
#: a tensile strain of 1e-4, where the repulsion eps sigma / rho^2 it would add is
#: negligible; the elastic waves of a quasi-static run put ~25 % of a block in
#: tension below it, ~2 % above it.
TENSION_FLOOR = 1e-4


@njit(cache=True)
def rotate_jaumann(sig, w01, w02, w12, dt, out):
    """out = Q sigma Q^T with the Hughes-Winget rotation Q = (I - A/2)^-1 (I + A/2),
    A = W dt, W the spin with W[0,1] = w01, W[0,2] = w02, W[1,2] = w12 (1/s).

    Cayley form for S = A/2 = [[0, a, b], [-a, 0, c], [-b, -c, 0]]:
    Q = I + 2 (S + S^2) / (1 + a^2 + b^2 + c^2). Scalars only: this runs per particle."""
    a = 0.5 * dt * w01
    b = 0.5 * dt * w02
    c = 0.5 * dt * w12
    f = 2.0 / (1.0 + a * a + b * b + c * c)
    # S^2 entries
    s00 = -a * a - b * b
    s11 = -a * a - c * c
    s22 = -b * b - c * c
    s01 = -b * c
    s02 = a * c
    s12 = -a * b
    q00 = 1.0 + f * s00
    q01 = f * (a + s01)
    q02 = f * (b + s02)
    q10 = f * (-a + s01)
    q11 = 1.0 + f * s11
    q12 = f * (c + s12)
    q20 = f * (-b + s02)
    q21 = f * (-c + s12)
    q22 = 1.0 + f * s22
    x00, x11, x22, x01, x12, x20 = sig[0], sig[1], sig[2], sig[3], sig[4], sig[5]
    # T = Q sigma
    t00 = q00 * x00 + q01 * x01 + q02 * x20
    t01 = q00 * x01 + q01 * x11 + q02 * x12
    t02 = q00 * x20 + q01 * x12 + q02 * x22
    t10 = q10 * x00 + q11 * x01 + q12 * x20
    t11 = q10 * x01 + q11 * x11 + q12 * x12
    t12 = q10 * x20 + q11 * x12 + q12 * x22
    t20 = q20 * x00 + q21 * x01 + q22 * x20
    t21 = q20 * x01 + q21 * x11 + q22 * x12
    t22 = q20 * x20 + q21 * x12 + q22 * x22
    # out = T Q^T
    out[0] = t00 * q00 + t01 * q01 + t02 * q02
    out[1] = t10 * q10 + t11 * q11 + t12 * q12
    out[2] = t20 * q20 + t21 * q21 + t22 * q22
    out[3] = t00 * q10 + t01 * q11 + t02 * q12
    out[4] = t10 * q20 + t11 * q21 + t12 * q22
    out[5] = t20 * q00 + t21 * q01 + t22 * q02


@njit(cache=True, inline="always")
def _rotate_columns(m, p, r, c, s):
    """Columns p, r of the 3 x 3 m <- (c m_p - s m_r, s m_p + c m_r) (a Givens step)."""
    for k in range(3):
        mkp = m[k, p]
        mkr = m[k, r]
        m[k, p] = c * mkp - s * mkr
        m[k, r] = s * mkp + c * mkr


@njit(cache=True)
def symmetric_eigen(a, vals, vecs):
    """Eigenvalues and eigenvectors (columns) of a symmetric 3x3 by cyclic Jacobi;
    `a` is overwritten (it ends diagonal). No allocation: this runs per particle."""
    for r in range(3):
        for k in range(3):
            vecs[r, k] = 1.0 if r == k else 0.0
    for _ in range(30):
        off = a[0, 1] ** 2 + a[0, 2] ** 2 + a[1, 2] ** 2
        if off <= 1e-24 * (a[0, 0] ** 2 + a[1, 1] ** 2 + a[2, 2] ** 2) + 1e-300:
            break
        for p in range(2):
            for r in range(p + 1, 3):
                if a[p, r] == 0.0:
                    continue
                th = 0.5 * (a[r, r] - a[p, p]) / a[p, r]
                t = (1.0 if th >= 0.0 else -1.0) / (abs(th) + math.sqrt(th * th + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                # a <- G^T a G, vecs <- vecs G (G the plane rotation in p, r)
                _rotate_columns(a, p, r, c, s)
                _rotate_columns(a.T, p, r, c, s)
                _rotate_columns(vecs, p, r, c, s)
    for k in range(3):
        vals[k] = a[k, k]


#: Relative accuracy of `largest_principal` near repeated roots, where acos loses
#: half the digits (~sqrt(machine eps)); the tension gate keeps this margin.
PRINCIPAL_RTOL = 1e-7


@njit(cache=True, inline="always")
def _principal_angle(s0, s1, s2, s3, s4, s5):
    """Mean q, deviatoric scale p and angle th of a Voigt stress's principal values,
    q + 2 p cos(th + 2 pi k / 3) (the trigonometric roots of the characteristic cubic)."""
    q = (s0 + s1 + s2) / 3.0
    d0, d1, d2 = s0 - q, s1 - q, s2 - q
    p = math.sqrt((d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * (s3 * s3 + s4 * s4 + s5 * s5)) / 6.0)
    if p == 0.0:
        return q, 0.0, 0.0
    # B = (A - q I) / p, scaled first so that p^3 cannot underflow; r = det(B) / 2
    ip = 1.0 / p
    b0, b1, b2, b3, b4, b5 = d0 * ip, d1 * ip, d2 * ip, s3 * ip, s4 * ip, s5 * ip
    det = b0 * (b1 * b2 - b4 * b4) - b3 * (b3 * b2 - b4 * b5) + b5 * (b3 * b4 - b1 * b5)
    return q, p, math.acos(min(1.0, max(-1.0, 0.5 * det))) / 3.0


@njit(cache=True, inline="always")
def largest_principal(s0, s1, s2, s3, s4, s5):
    """Largest eigenvalue of the symmetric stress (Voigt xx, yy, zz, xy, yz, zx), in
    closed form, and the scale |mean| + deviatoric norm its error is relative to
    (PRINCIPAL_RTOL)."""
    q, p, th = _principal_angle(s0, s1, s2, s3, s4, s5)
    return q + 2.0 * p * math.cos(th), abs(q) + p


@njit(cache=True, inline="always")
def principal_extremes(s0, s1, s2, s3, s4, s5):
    """Largest and smallest principal stresses (Pa) of a Voigt stress, closed form."""
    q, p, th = _principal_angle(s0, s1, s2, s3, s4, s5)
    return q + 2.0 * p * math.cos(th), q + 2.0 * p * math.cos(th + 2.0 * math.pi / 3.0)


@njit(cache=True)
def fails(par, sig) -> bool:
    """The failure criterion of a material row (solver/materials/failure.py): the
    largest principal stress at the tensile strength P_FT, or, with some principal
    tension (s1 > 0), the Mohr-Coulomb line (s1 - s3)/2 + (s1 + s3)/2 sin(phi) >= P_FS
    (tension positive)."""
    s1, s3 = principal_extremes(sig[0], sig[1], sig[2], sig[3], sig[4], sig[5])
    if s1 >= par[P_FT]:
        return True
    # no principal tension: the foam crushes (the plasticity's cap) rather than
    # fractures; the line fitted to tension and shear would otherwise fail it in
    # uniaxial compression at 1.15-2.2 times its crush stress
    if s1 <= 0.0:
        return False
    return 0.5 * (s1 - s3) + 0.5 * (s1 + s3) * par[P_FSIN] >= par[P_FS]


@njit(cache=True, inline="always")
def compression_only(out):
    """out <- its mean stress if compressive, else zero (a failed particle)."""
    m = min(0.0, (out[0] + out[1] + out[2]) / 3.0)
    for k in range(3):
        out[k] = m
        out[k + 3] = 0.0


@njit(cache=True, inline="always")
def residual_shear(par, sig, m, deps, ev, out):
    """Add a failed particle's friction-like deviator to out (its pressure, from
    compression_only): the old deviator of sig (mean m) plus 2 G (deps - ev I), with
    sqrt(J2) returned radially to mu p (P_FMU, p = -out[0] >= 0). Tensorial Voigt
    shear entries: s_xy = 2 G eps_xy, J2 = (s_xx^2 + s_yy^2 + s_zz^2) / 2 + s_xy^2 +
    s_yz^2 + s_zx^2."""
    p = -out[0]
    lim = par[P_FMU] * p
    if not lim > 0.0:
        return
    g2 = 2.0 * par[P_G]
    d0 = sig[0] - m + g2 * (deps[0] - ev)
    d1 = sig[1] - m + g2 * (deps[1] - ev)
    d2 = sig[2] - m + g2 * (deps[2] - ev)
    d3 = sig[3] + g2 * deps[3]
    d4 = sig[4] + g2 * deps[4]
    d5 = sig[5] + g2 * deps[5]
    q = math.sqrt(0.5 * (d0 * d0 + d1 * d1 + d2 * d2) + d3 * d3 + d4 * d4 + d5 * d5)
    f = 1.0 if q <= lim else lim / q
    out[0] += f * d0
    out[1] += f * d1
    out[2] += f * d2
    out[3] = f * d3
    out[4] = f * d4
    out[5] = f * d5


@njit(cache=True)
def update_with_failure(kind, par, ceps, csig, n, sig, deps, st, out, vsig, vdeps):
    """update_point with the failure option (module docstring): a material without a
    criterion (par[P_FT] <= 0) is update_point itself. vsig, vdeps: (6,) scratch.
    Returns update_point's status."""
    if par[P_FT] <= 0.0:
        return update_point(kind, par, ceps, csig, n, sig, deps, st, out)
    if st[S_FAILED] > 0.0:
        m = (sig[0] + sig[1] + sig[2]) / 3.0
        ev = (deps[0] + deps[1] + deps[2]) / 3.0
        for k in range(3):
            vsig[k] = m
            vdeps[k] = ev
            vsig[k + 3] = 0.0
            vdeps[k + 3] = 0.0
        status = update_point(kind, par, ceps, csig, n, vsig, vdeps, st, out)
        compression_only(out)
        residual_shear(par, sig, m, deps, ev, out)
        return status
    status = update_point(kind, par, ceps, csig, n, sig, deps, st, out)
    if fails(par, out):
        st[S_FAILED] = 1.0
        # the deviator it had when it failed, held to the residual cone at once
        for k in range(6):
            vsig[k] = out[k]
            vdeps[k] = 0.0
        compression_only(out)
        residual_shear(par, vsig, (vsig[0] + vsig[1] + vsig[2]) / 3.0, vdeps, 0.0, out)
    return status


@njit(cache=True)
def artificial_stress(sig, rho, eps, floor, out, work, vals, vecs):
    """Gray-Monaghan-Swift artificial stress / rho^2 (Voigt) of one particle; True if
    non-zero. Only principal stresses above `floor` (Pa) get a repulsive counterpart:
    round-off tension in an unloaded body is not worth a pair pass. work (3, 3),
    vals (3,) and vecs (3, 3) are scratch, so nothing is allocated per particle."""
    for k in range(6):
        out[k] = 0.0
    # Gates, cheapest first: no principal stress can be tensile if every Gershgorin
    # disc lies below the floor (the usual case in a crushing foam); then the
    # closed-form largest principal stress; the eigenvectors (Jacobi) are only
    # needed for the few particles really in tension.
    if (sig[0] + abs(sig[3]) + abs(sig[5]) <= floor and sig[1] + abs(sig[3]) + abs(sig[4]) <= floor
            and sig[2] + abs(sig[4]) + abs(sig[5]) <= floor):
        return False
    top, scale = largest_principal(sig[0], sig[1], sig[2], sig[3], sig[4], sig[5])
    if top + PRINCIPAL_RTOL * scale <= floor:
        return False
    work[0, 0], work[1, 1], work[2, 2] = sig[0], sig[1], sig[2]
    work[0, 1] = work[1, 0] = sig[3]
    work[1, 2] = work[2, 1] = sig[4]
    work[0, 2] = work[2, 0] = sig[5]
    symmetric_eigen(work, vals, vecs)
    any_t = False
    for a in range(3):
        if vals[a] > floor:
            any_t = True
            ra = -eps * vals[a] / (rho * rho)
            e0, e1, e2 = vecs[0, a], vecs[1, a], vecs[2, a]
            out[0] += ra * e0 * e0
            out[1] += ra * e1 * e1
            out[2] += ra * e2 * e2
            out[3] += ra * e0 * e1
            out[4] += ra * e1 * e2
            out[5] += ra * e2 * e0
    return any_t


@njit(cache=True, parallel=True)
def update_particles(L, dt, rho, rho0, h0, h, mass, sig, state, mat, eint, kinds, par, ceps,
                     csig, cn, eps_as, max_rho_ratio, srho2, rstress, has_r, csound, nchunk, bad):
    """Advance density, h, stress and material state of every particle by dt (s).

    The density is capped at max_rho_ratio rho0 (a particle trapped at a sharp edge
    must not shrink its h to nothing). Writes srho2 = sigma / rho^2, the artificial
    stress, csound = sqrt(M / rho) and eint += V sigma : D dt (J). bad[c] receives
    the first particle (row) of chunk c whose stress update did not converge, else -1."""
    n = rho.shape[0]
    for c in prange(nchunk):
        lo, hi = chunk_bounds(n, nchunk, c)
        bad[c] = -1
        rot = np.empty(6)
        deps = np.empty(6)
        out = np.empty(6)
        eig_a = np.empty((3, 3))
        eig_vals = np.empty(3)
        eig_vecs = np.empty((3, 3))
        vsig = np.empty(6)
        vdeps = np.empty(6)
        for i in range(lo, hi):
            d00 = L[i, 0]
            d11 = L[i, 4]
            d22 = L[i, 8]
            d01 = 0.5 * (L[i, 1] + L[i, 3])
            d12 = 0.5 * (L[i, 5] + L[i, 7])
            d20 = 0.5 * (L[i, 6] + L[i, 2])
            rotate_jaumann(sig[i], 0.5 * (L[i, 1] - L[i, 3]), 0.5 * (L[i, 2] - L[i, 6]),
                           0.5 * (L[i, 5] - L[i, 7]), dt, rot)
            deps[0] = d00 * dt
            deps[1] = d11 * dt
            deps[2] = d22 * dt
            deps[3] = d01 * dt
            deps[4] = d12 * dt
            deps[5] = d20 * dt
            m = mat[i]
            status = update_with_failure(kinds[m], par[m], ceps[m], csig[m], cn[m], rot, deps,
                                         state[i], out, vsig, vdeps)
            if status == ST_NOT_CONVERGED and bad[c] < 0:
                bad[c] = i
            vol = mass[i] / rho[i]
            work = 0.0
            for k in range(6):
                wk = 1.0 if k < 3 else 2.0
                work += wk * 0.5 * (rot[k] + out[k]) * deps[k]
                sig[i, k] = out[k]
            eint[i] += vol * work
            rho[i] = min(rho[i] * math.exp(-(d00 + d11 + d22) * dt), max_rho_ratio * rho0[i])
            h[i] = h0[i] * (rho0[i] / rho[i]) ** (1.0 / 3.0)
            r2 = rho[i] * rho[i]
            for k in range(6):
                srho2[i, k] = out[k] / r2
            pmod = par[m, P_K] + 4.0 / 3.0 * par[m, P_G]
            has_r[i] = eps_as > 0.0 and artificial_stress(out, rho[i], eps_as,
                                                          TENSION_FLOOR * pmod, rstress[i],
                                                          eig_a, eig_vals, eig_vecs)
            csound[i] = math.sqrt(pmod / rho[i])
