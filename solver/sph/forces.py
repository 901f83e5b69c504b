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

from .kernel import dw_dr_over_r_inv, w

#: Fast-math flags without 'nnan'/'ninf': vectorises, keeps NaN checks meaningful.
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}
#: Smallest determinant of the kernel moment matrix that is still inverted: a
#: corner particle of a thin bar has ~0.02; an isolated one tends to 0.
DET_MIN = 1e-3
#: Accumulators of the velocity-gradient pass: 9 of L (raw), 6 of the moment matrix.
NVG = 15


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def gradient_sums(x, v, h, xs, vs, vols, hs, rows, start, index, first, out):
    """Raw velocity-gradient and moment sums of the target rows `rows` over sources
    (xs, vs, volumes vols = m / rho (m^3), hs); out (n, NVG) rows are overwritten if
    `first`, else added to. Only rows with sources need visiting (the ghost pass)."""
    for r in prange(rows.shape[0]):
        i = rows[r]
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
            inv_h = 2.0 / (hi + hs[j])
            q = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2) * inv_h
            wv = -vols[j] * dw_dr_over_r_inv(q, inv_h)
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
def _pair_acc(i, x, v, h, rho, srho2, csound, j, xs, vs, ms, hs, rhos, ss, cs, alpha, beta):
    """Acceleration (m/s^2) of target i due to source j from stress and viscosity;
    zero outside the support. Indices, not row views, are passed: a view per pair
    costs more than the pair."""
    r0 = x[i, 0] - xs[j, 0]
    r1 = x[i, 1] - xs[j, 1]
    r2 = x[i, 2] - xs[j, 2]
    rr = r0 * r0 + r1 * r1 + r2 * r2
    inv_h = 2.0 / (h[i] + hs[j])
    q = math.sqrt(rr) * inv_h
    fw = ms[j] * dw_dr_over_r_inv(q, inv_h)
    vr = min(0.0, (v[i, 0] - vs[j, 0]) * r0 + (v[i, 1] - vs[j, 1]) * r1
             + (v[i, 2] - vs[j, 2]) * r2)
    # Monaghan viscosity, branch-free: zero unless approaching (vr < 0)
    mu = vr * inv_h / (rr * inv_h * inv_h + 0.01)
    pi = (-alpha * 0.5 * (csound[i] + cs[j]) * mu + beta * mu * mu) * 2.0 / (rho[i] + rhos[j])
    t0 = srho2[i, 0] + ss[j, 0] - pi
    t1 = srho2[i, 1] + ss[j, 1] - pi
    t2 = srho2[i, 2] + ss[j, 2] - pi
    t3 = srho2[i, 3] + ss[j, 3]
    t4 = srho2[i, 4] + ss[j, 4]
    t5 = srho2[i, 5] + ss[j, 5]
    # Voigt (xx, yy, zz, xy, yz, zx) times r, weighted by m_j F
    return (fw * (t0 * r0 + t3 * r1 + t5 * r2), fw * (t3 * r0 + t1 * r1 + t4 * r2),
            fw * (t5 * r0 + t4 * r1 + t2 * r2))


@njit(cache=True, inline="always")
def _pair_art(i, j, x, h, dx0, rstress, n_exp):
    """f_ij^n (R_i + R_j) . grad_i W_ij of the pair (i, j) (m/s^2 per kg of source
    mass): times m_j the artificial-stress acceleration of i, times -m_i that of j.
    Both particles from the same arrays."""
    r0 = x[i, 0] - x[j, 0]
    r1 = x[i, 1] - x[j, 1]
    r2 = x[i, 2] - x[j, 2]
    inv_h = 2.0 / (h[i] + h[j])
    q = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2) * inv_h
    qd = 0.5 * (dx0[i] + dx0[j]) * inv_h
    # f = W(q) / W(qd): the kernel's normalisation cancels
    t = max(0.0, 1.0 - 0.5 * q)
    td = 1.0 - 0.5 * qd
    t2 = t * t
    td2 = td * td
    f1 = t2 * t2 * (2.0 * q + 1.0) / (td2 * td2 * (2.0 * qd + 1.0))
    # f^n by multiplication: n is an integer, and a pow() here (even one behind a
    # branch, which LLVM turns into a select) costs more than the rest of the pair
    f = f1
    for _ in range(n_exp - 1):
        f *= f1
    fw = f * dw_dr_over_r_inv(q, inv_h)
    t0 = rstress[i, 0] + rstress[j, 0]
    t1 = rstress[i, 1] + rstress[j, 1]
    t2 = rstress[i, 2] + rstress[j, 2]
    t3 = rstress[i, 3] + rstress[j, 3]
    t4 = rstress[i, 4] + rstress[j, 4]
    t5 = rstress[i, 5] + rstress[j, 5]
    return (fw * (t0 * r0 + t3 * r1 + t5 * r2), fw * (t3 * r0 + t1 * r1 + t4 * r2),
            fw * (t5 * r0 + t4 * r1 + t2 * r2))


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def accelerations(x, v, mass, rho, h, srho2, csound, start, index, alpha, beta, acc):
    """Write the SPH acceleration (n, 3, m/s^2) from stress and viscosity of the real
    neighbours; srho2 (n, 6): sigma / rho^2 (Voigt); csound (n,) m/s."""
    for i in prange(x.shape[0]):
        a0 = a1 = a2 = 0.0
        for k in range(start[i], start[i + 1]):
            c0, c1, c2 = _pair_acc(i, x, v, h, rho, srho2, csound, index[k], x, v, mass, h, rho,
                                   srho2, csound, alpha, beta)
            a0 += c0
            a1 += c1
            a2 += c2
        acc[i, 0] = a0
        acc[i, 1] = a1
        acc[i, 2] = a2


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def accelerations_with_art(x, v, mass, rho, h, dx0, srho2, rstress, has_r, csound, start, index,
                           alpha, beta, n_exp, acc):
    """`accelerations` plus the artificial stress (rstress (n, 6): R / rho^2; has_r
    (n,) bool: the particle carries one), fused into the same pair loop (a separate
    pass or a serial scatter cost more); used only when some particle is in tension."""
    for i in prange(x.shape[0]):
        a0 = a1 = a2 = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            c0, c1, c2 = _pair_acc(i, x, v, h, rho, srho2, csound, j, x, v, mass, h, rho,
                                   srho2, csound, alpha, beta)
            d0, d1, d2 = _pair_art(i, j, x, h, dx0, rstress, n_exp)
            mj_on = mass[j] if (has_r[i] or has_r[j]) else 0.0
            d0 *= mj_on
            d1 *= mj_on
            d2 *= mj_on
            a0 += c0 + d0
            a1 += c1 + d1
            a2 += c2 + d2
        acc[i, 0] = a0
        acc[i, 1] = a1
        acc[i, 2] = a2


@njit(cache=True)
def artificial_scatter(x, mass, h, dx0, rstress, has_r, active, start, index, n_exp, acc):
    """Add the artificial-stress accelerations (m/s^2) of every pair in which a
    particle of `active` (the rows with has_r) takes part, each pair once, both sides.
    Serial: cheaper than a full pair pass while few particles are in tension."""
    for i in active:
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if has_r[j] and j < i:
                continue  # this pair is added from j
            c0, c1, c2 = _pair_art(i, j, x, h, dx0, rstress, n_exp)
            mj = mass[j]
            acc[i, 0] += mj * c0
            acc[i, 1] += mj * c1
            acc[i, 2] += mj * c2
            # reaction on j: grad_j W = -grad_i W, with the source mass m_i
            mi = mass[i]
            acc[j, 0] -= mi * c0
            acc[j, 1] -= mi * c1
            acc[j, 2] -= mi * c2


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def ghost_accelerations(x, v, rho, h, srho2, csound, xg, vg, mg, rhog, hg, sg, cg, wall_of,
                        rows, start, index, alpha, beta, out):
    """Acceleration (m/s^2) of each real particle of `rows` (those with ghost
    neighbours) due to the ghosts of each wall: out (n, nwall, 3), those rows
    overwritten (the others stay zero from the last neighbour build). Stress and
    viscosity only: the artificial stress of a ghost pair would only matter for a
    specimen pulled off a wall."""
    nw = out.shape[1]
    for r in prange(rows.shape[0]):
        i = rows[r]
        for wl in range(nw):
            out[i, wl, 0] = 0.0
            out[i, wl, 1] = 0.0
            out[i, wl, 2] = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            c0, c1, c2 = _pair_acc(i, x, v, h, rho, srho2, csound, j, xg, vg, mg, hg, rhog, sg,
                                   cg, alpha, beta)
            wl = wall_of[j]
            out[i, wl, 0] += c0
            out[i, wl, 1] += c1
            out[i, wl, 2] += c2
