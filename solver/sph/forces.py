"""The two SPH pair passes: velocity gradient (with continuity) and accelerations.

Notation: r = x_i - x_j, h_ij = (h_i + h_j) / 2, grad_i W_ij = F r with
F = (dW/dr)/r, V_j = m_j / rho_j. Sources j are the real particles and, in a second
call, the wall ghosts (ghosts.py), which complete the kernel next to walls.

Velocity gradient (L_ab = d v_a / d x_b), with the optional kernel-gradient
correction (Randles-Libersky / Bonet-Lok) that makes it exact for linear fields,
also at free surfaces and body contacts where the kernel is truncated:
    L_i = [sum_j V_j (v_j - v_i) (x) grad_i W] . B_i,
    B_i = [sum_j V_j (x_j - x_i) (x) grad_i W]^-1.
Continuity: d rho_i / dt = -rho_i tr L_i (stress.py).

Momentum (symmetric, so it conserves linear momentum pair by pair):
    dv_i/dt = sum_j m_j (sigma_i / rho_i^2 + sigma_j / rho_j^2 - Pi_ij I
                         + f_ij^n (R_i + R_j)) . grad_i W_ij
with Monaghan viscosity Pi_ij = (-alpha c_ij mu_ij + beta mu_ij^2) / rho_ij,
mu_ij = h_ij (v_ij . r) / (r^2 + 0.01 h_ij^2) when approaching, and the
Gray-Monaghan-Swift artificial stress R (already divided by rho^2) with
f_ij = W(r_ij) / W(dp_ij), dp the initial spacing. The momentum sum is not
corrected: a corrected (pair-averaged B) form under-stresses the particle layer
next to a truncation, and a crushing foam then localises away from it.

The passes compile with fast-math flags that let LLVM vectorise (reassociation,
contraction) but keep NaN/inf semantics, so blow-ups stay detectable.
"""
from __future__ import annotations

import math

from numba import njit, prange

from .kernel import dw_dr_over_r, w

#: Fast-math flags without 'nnan'/'ninf': vectorises, keeps NaN checks meaningful.
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}
#: Smallest determinant of the kernel moment matrix that is still inverted: a
#: corner particle of a thin bar has ~0.02; an isolated one tends to 0.
DET_MIN = 1e-3
#: Accumulators of the velocity-gradient pass: 9 of L (raw), 6 of the moment matrix.
NVG = 15


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def gradient_sums(x, v, h, xs, vs, ms, rhos, hs, start, index, first, out):
    """Raw velocity-gradient and moment sums of every target i over sources
    (xs, vs, ms, rhos, hs); out (n, NVG) is overwritten if `first`, else added to."""
    for i in prange(x.shape[0]):
        xi0, xi1, xi2 = x[i, 0], x[i, 1], x[i, 2]
        vi0, vi1, vi2 = v[i, 0], v[i, 1], v[i, 2]
        hi = h[i]
        l00 = l01 = l02 = l10 = l11 = l12 = l20 = l21 = l22 = 0.0
        m00 = m11 = m22 = m01 = m12 = m20 = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            r0 = xi0 - xs[j, 0]
            r1 = xi1 - xs[j, 1]
            r2 = xi2 - xs[j, 2]
            hij = 0.5 * (hi + hs[j])
            q = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2) / hij
            wv = -ms[j] / rhos[j] * dw_dr_over_r(q, hij)
            d0 = (vi0 - vs[j, 0]) * wv
            d1 = (vi1 - vs[j, 1]) * wv
            d2 = (vi2 - vs[j, 2]) * wv
            l00 += d0 * r0
            l01 += d0 * r1
            l02 += d0 * r2
            l10 += d1 * r0
            l11 += d1 * r1
            l12 += d1 * r2
            l20 += d2 * r0
            l21 += d2 * r1
            l22 += d2 * r2
            m00 += wv * r0 * r0
            m11 += wv * r1 * r1
            m22 += wv * r2 * r2
            m01 += wv * r0 * r1
            m12 += wv * r1 * r2
            m20 += wv * r2 * r0
        vals = (l00, l01, l02, l10, l11, l12, l20, l21, l22, m00, m11, m22, m01, m12, m20)
        for c in range(NVG):
            out[i, c] = vals[c] if first else out[i, c] + vals[c]


@njit(cache=True, parallel=True)
def finish_gradient(sums, correct, L):
    """L (n, 9, row-major, 1/s) from the raw sums, corrected by the inverse moment
    matrix where `correct` and the matrix is well conditioned (det > DET_MIN)."""
    for i in prange(sums.shape[0]):
        s = sums[i]
        m00, m11, m22, m01, m12, m20 = s[9], s[10], s[11], s[12], s[13], s[14]
        det = (m00 * (m11 * m22 - m12 * m12) - m01 * (m01 * m22 - m12 * m20)
               + m20 * (m01 * m12 - m11 * m20))
        if correct and det > DET_MIN:
            inv = 1.0 / det
            b00 = (m11 * m22 - m12 * m12) * inv
            b01 = (m20 * m12 - m01 * m22) * inv
            b02 = (m01 * m12 - m20 * m11) * inv
            b11 = (m00 * m22 - m20 * m20) * inv
            b12 = (m01 * m20 - m00 * m12) * inv
            b22 = (m00 * m11 - m01 * m01) * inv
        else:
            b00 = b11 = b22 = 1.0
            b01 = b02 = b12 = 0.0
        for a in range(3):
            la0, la1, la2 = s[3 * a], s[3 * a + 1], s[3 * a + 2]
            L[i, 3 * a] = la0 * b00 + la1 * b01 + la2 * b02
            L[i, 3 * a + 1] = la0 * b01 + la1 * b11 + la2 * b12
            L[i, 3 * a + 2] = la0 * b02 + la1 * b12 + la2 * b22


@njit(cache=True, inline="always")
def _pair_acc(r0, r1, r2, dv0, dv1, dv2, hi, hj, mj, rhoi, rhoj, ci, cj, si, sj, ri, rj,
              any_r, dpi, dpj, alpha, beta, n_exp):
    """Acceleration (m/s^2) of i due to one source j; zero outside the support."""
    rr = r0 * r0 + r1 * r1 + r2 * r2
    hij = 0.5 * (hi + hj)
    q = math.sqrt(rr) / hij
    if q >= 2.0:
        return 0.0, 0.0, 0.0
    fw = mj * dw_dr_over_r(q, hij)
    t0 = si[0] + sj[0]
    t1 = si[1] + sj[1]
    t2 = si[2] + sj[2]
    t3 = si[3] + sj[3]
    t4 = si[4] + sj[4]
    t5 = si[5] + sj[5]
    vr = dv0 * r0 + dv1 * r1 + dv2 * r2
    if vr < 0.0:
        mu = hij * vr / (rr + 0.01 * hij * hij)
        pi = (-alpha * 0.5 * (ci + cj) * mu + beta * mu * mu) / (0.5 * (rhoi + rhoj))
        t0 -= pi
        t1 -= pi
        t2 -= pi
    if any_r:
        f = w(q, hij) / w(0.5 * (dpi + dpj) / hij, hij)
        f = f * f
        f = f * f if n_exp == 4 else f ** (0.5 * n_exp)
        t0 += f * (ri[0] + rj[0])
        t1 += f * (ri[1] + rj[1])
        t2 += f * (ri[2] + rj[2])
        t3 += f * (ri[3] + rj[3])
        t4 += f * (ri[4] + rj[4])
        t5 += f * (ri[5] + rj[5])
    # Voigt (xx, yy, zz, xy, yz, zx) times r, weighted by m_j F
    return (fw * (t0 * r0 + t3 * r1 + t5 * r2), fw * (t3 * r0 + t1 * r1 + t4 * r2),
            fw * (t5 * r0 + t4 * r1 + t2 * r2))


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def accelerations(x, v, mass, rho, h, dx0, srho2, rstress, has_r, csound, start, index,
                  alpha, beta, n_exp, acc):
    """Write the SPH acceleration (n, 3, m/s^2) from the real neighbours.

    srho2 (n, 6): sigma / rho^2 (Voigt); rstress (n, 6): artificial stress / rho^2;
    has_r (n,) bool: particle has a non-zero artificial stress; csound (n,) m/s."""
    for i in prange(x.shape[0]):
        a0 = a1 = a2 = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            c0, c1, c2 = _pair_acc(x[i, 0] - x[j, 0], x[i, 1] - x[j, 1], x[i, 2] - x[j, 2],
                                   v[i, 0] - v[j, 0], v[i, 1] - v[j, 1], v[i, 2] - v[j, 2],
                                   h[i], h[j], mass[j], rho[i], rho[j], csound[i], csound[j],
                                   srho2[i], srho2[j], rstress[i], rstress[j],
                                   has_r[i] or has_r[j], dx0[i], dx0[j], alpha, beta, n_exp)
            a0 += c0
            a1 += c1
            a2 += c2
        acc[i, 0] = a0
        acc[i, 1] = a1
        acc[i, 2] = a2


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def ghost_accelerations(x, v, rho, h, dx0, srho2, rstress, has_r, csound, xg, vg, mg, rhog, hg,
                        dxg, sg, rg, hrg, cg, wall_of, start, index, alpha, beta, n_exp, out):
    """Acceleration (m/s^2) of each real particle due to the ghosts of each wall:
    out (n, nwall, 3), overwritten."""
    nw = out.shape[1]
    for i in prange(x.shape[0]):
        for wl in range(nw):
            out[i, wl, 0] = 0.0
            out[i, wl, 1] = 0.0
            out[i, wl, 2] = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            c0, c1, c2 = _pair_acc(x[i, 0] - xg[j, 0], x[i, 1] - xg[j, 1], x[i, 2] - xg[j, 2],
                                   v[i, 0] - vg[j, 0], v[i, 1] - vg[j, 1], v[i, 2] - vg[j, 2],
                                   h[i], hg[j], mg[j], rho[i], rhog[j], csound[i], cg[j],
                                   srho2[i], sg[j], rstress[i], rg[j], has_r[i] or hrg[j],
                                   dx0[i], dxg[j], alpha, beta, n_exp)
            wl = wall_of[j]
            out[i, wl, 0] += c0
            out[i, wl, 1] += c1
            out[i, wl, 2] += c2
