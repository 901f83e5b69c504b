"""The two SPH pair passes: velocity gradient (with continuity) and accelerations.

Notation: r = x_i - x_j, h_ij = (h_i + h_j) / 2, grad_i W_ij = F r with
F = (dW/dr)/r, V_j = m_j / rho_j.

Velocity gradient (L_ab = d v_a / d x_b), with the optional kernel-gradient
correction (Randles-Libersky / Bonet-Lok) that makes it exact for linear fields,
also at free surfaces and walls where the kernel is truncated:
    L_i = [sum_j V_j (v_j - v_i) (x) grad_i W] . B_i,
    B_i = [sum_j V_j (x_j - x_i) (x) grad_i W]^-1.
Continuity: d rho_i / dt = -rho_i tr L_i.

Momentum (symmetric, so it conserves linear momentum pair by pair):
    dv_i/dt = sum_j m_j (sigma_i / rho_i^2 + sigma_j / rho_j^2 - Pi_ij I
                         + f_ij^n (R_i + R_j)) . (B_i + B_j)/2 grad_i W_ij
The pair-averaged correction (Bonet & Lok 1999) restores the missing kernel
moment next to walls and free surfaces, where a plain sum underestimates the
stress divergence (a confined bar carries waves ~20 % slow without it).
with Monaghan viscosity Pi_ij = (-alpha c_ij mu_ij + beta mu_ij^2) / rho_ij,
mu_ij = h_ij (v_ij . r) / (r^2 + 0.01 h_ij^2) when approaching, and the
Gray-Monaghan-Swift artificial stress R (already divided by rho^2) with
f_ij = W(r_ij) / W(dp_ij), dp the initial spacing.

Both passes compile with fast-math flags that let LLVM vectorise (reassociation,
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


@njit(cache=True, inline="always")
def _correction(m00, m11, m22, m01, m12, m20):
    """Inverse of the symmetric moment matrix, or the identity when ill-conditioned.

    Returns the 9 entries b00..b22 row by row. A particle with too few neighbours
    (det < DET_MIN) keeps the plain gradient rather than amplifying noise."""
    det = (m00 * (m11 * m22 - m12 * m12) - m01 * (m01 * m22 - m12 * m20)
           + m20 * (m01 * m12 - m11 * m20))
    if not (det > DET_MIN):
        return 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    inv = 1.0 / det
    b00 = (m11 * m22 - m12 * m12) * inv
    b01 = (m20 * m12 - m01 * m22) * inv
    b02 = (m01 * m12 - m20 * m11) * inv
    b11 = (m00 * m22 - m20 * m20) * inv
    b12 = (m01 * m20 - m00 * m12) * inv
    b22 = (m00 * m11 - m01 * m01) * inv
    return b00, b01, b02, b01, b11, b12, b02, b12, b22


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def velocity_gradient(x, v, mass, rho, h, start, index, correct, L, B):
    """Write L (n, 9), row-major d v_a / d x_b (1/s), and the correction matrix B
    (n, 6, Voigt order of a symmetric matrix) of every particle."""
    for i in prange(x.shape[0]):
        xi0, xi1, xi2 = x[i, 0], x[i, 1], x[i, 2]
        vi0, vi1, vi2 = v[i, 0], v[i, 1], v[i, 2]
        hi = h[i]
        l00 = l01 = l02 = l10 = l11 = l12 = l20 = l21 = l22 = 0.0
        m00 = m11 = m22 = m01 = m12 = m20 = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            r0 = xi0 - x[j, 0]
            r1 = xi1 - x[j, 1]
            r2 = xi2 - x[j, 2]
            hij = 0.5 * (hi + h[j])
            q = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2) / hij
            wv = -mass[j] / rho[j] * dw_dr_over_r(q, hij)
            d0 = (vi0 - v[j, 0]) * wv
            d1 = (vi1 - v[j, 1]) * wv
            d2 = (vi2 - v[j, 2]) * wv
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
        if correct:
            b00, b01, b02, b10, b11, b12, b20, b21, b22 = _correction(m00, m11, m22, m01, m12, m20)
        else:
            b00, b01, b02, b10, b11, b12, b20, b21, b22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        B[i, 0] = b00
        B[i, 1] = b11
        B[i, 2] = b22
        B[i, 3] = b01
        B[i, 4] = b12
        B[i, 5] = b02
        L[i, 0] = l00 * b00 + l01 * b10 + l02 * b20
        L[i, 1] = l00 * b01 + l01 * b11 + l02 * b21
        L[i, 2] = l00 * b02 + l01 * b12 + l02 * b22
        L[i, 3] = l10 * b00 + l11 * b10 + l12 * b20
        L[i, 4] = l10 * b01 + l11 * b11 + l12 * b21
        L[i, 5] = l10 * b02 + l11 * b12 + l12 * b22
        L[i, 6] = l20 * b00 + l21 * b10 + l22 * b20
        L[i, 7] = l20 * b01 + l21 * b11 + l22 * b21
        L[i, 8] = l20 * b02 + l21 * b12 + l22 * b22


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def accelerations(x, v, mass, rho, h, dx0, srho2, rstress, has_r, csound, B, start, index,
                  alpha, beta, n_exp, acc):
    """Write the SPH acceleration (n, 3) in m/s^2 from stress, viscosity, artificial stress.

    srho2 (n, 6): sigma / rho^2 (Voigt); rstress (n, 6): artificial stress / rho^2;
    has_r (n,) bool: particle has a non-zero artificial stress; csound (n,) m/s;
    B (n, 6): correction matrices; the pair uses (B_i + B_j)/2, symmetric in i and j,
    so forces stay antisymmetric and linear momentum is conserved exactly."""
    for i in prange(x.shape[0]):
        xi0, xi1, xi2 = x[i, 0], x[i, 1], x[i, 2]
        vi0, vi1, vi2 = v[i, 0], v[i, 1], v[i, 2]
        s0, s1, s2, s3, s4, s5 = srho2[i, 0], srho2[i, 1], srho2[i, 2], srho2[i, 3], srho2[i, 4], srho2[i, 5]
        hi = h[i]
        ci = csound[i]
        rhoi = rho[i]
        a0 = a1 = a2 = 0.0
        c00, c11, c22, c01, c12, c02 = B[i, 0], B[i, 1], B[i, 2], B[i, 3], B[i, 4], B[i, 5]
        for k in range(start[i], start[i + 1]):
            j = index[k]
            r0 = xi0 - x[j, 0]
            r1 = xi1 - x[j, 1]
            r2 = xi2 - x[j, 2]
            rr = r0 * r0 + r1 * r1 + r2 * r2
            hij = 0.5 * (hi + h[j])
            q = math.sqrt(rr) / hij
            if q >= 2.0:
                continue
            fw = mass[j] * dw_dr_over_r(q, hij)
            t0 = s0 + srho2[j, 0]
            t1 = s1 + srho2[j, 1]
            t2 = s2 + srho2[j, 2]
            t3 = s3 + srho2[j, 3]
            t4 = s4 + srho2[j, 4]
            t5 = s5 + srho2[j, 5]
            vr = (vi0 - v[j, 0]) * r0 + (vi1 - v[j, 1]) * r1 + (vi2 - v[j, 2]) * r2
            if vr < 0.0:
                mu = hij * vr / (rr + 0.01 * hij * hij)
                pi = (-alpha * 0.5 * (ci + csound[j]) * mu + beta * mu * mu) / (0.5 * (rhoi + rho[j]))
                t0 -= pi
                t1 -= pi
                t2 -= pi
            if has_r[i] or has_r[j]:
                dp = 0.5 * (dx0[i] + dx0[j])
                f = w(q, hij) / w(dp / hij, hij)
                f = f * f
                f = f * f if n_exp == 4 else f ** (0.5 * n_exp)
                t0 += f * (rstress[i, 0] + rstress[j, 0])
                t1 += f * (rstress[i, 1] + rstress[j, 1])
                t2 += f * (rstress[i, 2] + rstress[j, 2])
                t3 += f * (rstress[i, 3] + rstress[j, 3])
                t4 += f * (rstress[i, 4] + rstress[j, 4])
                t5 += f * (rstress[i, 5] + rstress[j, 5])
            # corrected gradient direction g = (B_i + B_j)/2 r
            g0 = 0.5 * ((c00 + B[j, 0]) * r0 + (c01 + B[j, 3]) * r1 + (c02 + B[j, 5]) * r2)
            g1 = 0.5 * ((c01 + B[j, 3]) * r0 + (c11 + B[j, 1]) * r1 + (c12 + B[j, 4]) * r2)
            g2 = 0.5 * ((c02 + B[j, 5]) * r0 + (c12 + B[j, 4]) * r1 + (c22 + B[j, 2]) * r2)
            # Voigt (xx, yy, zz, xy, yz, zx) times g, weighted by m_j F
            a0 += fw * (t0 * g0 + t3 * g1 + t5 * g2)
            a1 += fw * (t3 * g0 + t1 * g1 + t4 * g2)
            a2 += fw * (t5 * g0 + t4 * g1 + t2 * g2)
        acc[i, 0] = a0
        acc[i, 1] = a1
        acc[i, 2] = a2
