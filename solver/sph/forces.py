"""The two SPH pair passes: velocity gradient (with continuity) and accelerations.

Notation: r = x_i - x_j, h_ij = (h_i + h_j) / 2, grad_i W_ij = F r with
F = (dW/dr)/r, V_j = m_j / rho_j. Sources j are the real particles, over the half
neighbour list (neighbours.py: each pair once, its terms added to both particles,
which the antisymmetry of grad W allows), and, in a second call, the wall ghosts
(ghosts.py), which complete the kernel next to walls (a gather over the cross list).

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
f_ij = W(r_ij) / W(dp_ij), dp the particles' current mean spacing
dx0 (rho0 / rho)^(1/3) = dx0 h / h0 (`accelerations`' dp), so that f = 1 at the
spacing of the neighbours whatever the density, as in Gray, Monaghan & Swift (2001),
whose h and spacing were fixed. The initial spacing (as before session 8) with h
following the density put a crushed particle's (rho = 2.2 rho0) neighbours at
f^4 = 14 and a close pair at f^4 ~ 660; a tensile neighbour's R then blew a crushed
cluster apart (benchmarks/indent_close_pair.py). grad W in the momentum sum is the
kernel's, held at its peak inside the inflection point (kernel.dw_dr_over_r_momentum:
against the compressive pairing of a crushed foam). The momentum sum is not
corrected: a corrected (pair-averaged B) form under-stresses the particle layer
next to a truncation, and a crushing foam then localises away from it.

The passes compile with fast-math flags that let LLVM vectorise (reassociation,
contraction) but keep NaN/inf semantics, so blow-ups stay detectable. Sums are
taken in a fixed order (row chunks, not threads), so a run does not depend on the
thread count; against the full-list gather of before it agrees to round-off.

Measured at 32^3 (benchmark case, 2 threads, shared machine, same session): the
half-list acceleration pass costs 0.39x the full-list gather; the velocity-gradient
pass, which scatters 15 sums per pair, costs about the same as its gather
(0.9-1.06x), the pair's arithmetic there being what the half list halves least.
"""
from __future__ import annotations

import math

from numba import njit, prange

from .kernel import dw_dr_over_r_inv, dw_dr_over_r_momentum, w

#: Fast-math flags without 'nnan'/'ninf': vectorises, keeps NaN checks meaningful.
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}
#: Smallest determinant of the kernel moment matrix that is still inverted: a
#: corner particle of a thin bar has ~0.02; an isolated one tends to 0.
DET_MIN = 1e-3
#: Accumulators of the velocity-gradient pass: 9 of L (raw), 6 of the moment matrix.
NVG = 15


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def gradient_sums(x, v, h, xs, vs, vols, hs, rows, start, index, first, out, held=None):
    """Raw velocity-gradient and moment sums of the target rows `rows` over sources
    (xs, vs, volumes vols = m / rho (m^3), hs); out (n, NVG) rows are overwritten if
    `first`, else added to. Only rows with sources need visiting (the ghost pass).
    held: None, the kernel's own gradient; else (True) the momentum equation's, held at
    its peak inside the inflection point, which the energy-consistent form takes in
    both passes so that its pair force is L's exact partner (the correction makes L
    exact for linear fields with either). A None argument is pruned at compile time
    (numba's dead-branch pruning), so the default pass is compiled as it was."""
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
            if held is None:
                wv = -vols[j] * dw_dr_over_r_inv(q, inv_h)
            else:
                wv = -vols[j] * dw_dr_over_r_momentum(q, inv_h)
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


@njit(cache=True, inline="always")
def _moment_inverse(s, correct):
    """(b00, b01, b02, b11, b12, b22) of B, the inverse of the moment matrix in the raw
    sums s (NVG,) where `correct` and it is well conditioned (det > DET_MIN), else I."""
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
    return b00, b01, b02, b11, b12, b22


@njit(cache=True, parallel=True)
def finish_gradient(sums, correct, L):
    """L (n, 9, row-major, 1/s) from the raw sums, corrected by the inverse moment
    matrix where `correct` and the matrix is well conditioned (det > DET_MIN)."""
    for i in prange(sums.shape[0]):
        s = sums[i]
        b00, b01, b02, b11, b12, b22 = _moment_inverse(s, correct)
        for a in range(3):
            la0, la1, la2 = s[3 * a], s[3 * a + 1], s[3 * a + 2]
            L[i, 3 * a] = la0 * b00 + la1 * b01 + la2 * b02
            L[i, 3 * a + 1] = la0 * b01 + la1 * b11 + la2 * b12
            L[i, 3 * a + 2] = la0 * b02 + la1 * b12 + la2 * b22


@njit(cache=True, parallel=True)
def consistent_rows(sums, correct, sig, vol, mass, sbw, wv):
    """The energy-consistent form's per-particle rows (`_pair_term_consistent`):
    sbw (n, 9, row-major) = sigma B V / m (m^2/s^2) and wv (n,) = V / m (m^3/kg), with
    sig (n, 6, Voigt, Pa) the stress the forces act with, vol (n, m^3) the volumes the
    velocity gradient was summed with and B its correction (from the same raw sums, so
    the pair force is that gradient's exact partner)."""
    for i in prange(sums.shape[0]):
        b00, b01, b02, b11, b12, b22 = _moment_inverse(sums[i], correct)
        f = vol[i] / mass[i]
        s0, s1, s2, s3, s4, s5 = sig[i, 0], sig[i, 1], sig[i, 2], sig[i, 3], sig[i, 4], sig[i, 5]
        # rows of sigma (xx xy zx / xy yy yz / zx yz zz) times B
        sbw[i, 0] = f * (s0 * b00 + s3 * b01 + s5 * b02)
        sbw[i, 1] = f * (s0 * b01 + s3 * b11 + s5 * b12)
        sbw[i, 2] = f * (s0 * b02 + s3 * b12 + s5 * b22)
        sbw[i, 3] = f * (s3 * b00 + s1 * b01 + s4 * b02)
        sbw[i, 4] = f * (s3 * b01 + s1 * b11 + s4 * b12)
        sbw[i, 5] = f * (s3 * b02 + s1 * b12 + s4 * b22)
        sbw[i, 6] = f * (s5 * b00 + s4 * b01 + s2 * b02)
        sbw[i, 7] = f * (s5 * b01 + s4 * b11 + s2 * b12)
        sbw[i, 8] = f * (s5 * b02 + s4 * b12 + s2 * b22)
        wv[i] = f


@njit(cache=True, inline="always")
def _pair_kinematics(i, x, v, h, rho, csound, j, xs, vs, hs, rhos, cs, alpha, beta):
    """(r, F, Pi_ij) of the pair: r = x_i - x_j (m), F the momentum equation's
    (dW/dr)/r (1/m^5) and the Monaghan viscosity Pi_ij (m^5/(kg s^2))."""
    r0 = x[i, 0] - xs[j, 0]
    r1 = x[i, 1] - xs[j, 1]
    r2 = x[i, 2] - xs[j, 2]
    rr = r0 * r0 + r1 * r1 + r2 * r2
    inv_h = 2.0 / (h[i] + hs[j])
    q = math.sqrt(rr) * inv_h
    fw = dw_dr_over_r_momentum(q, inv_h)
    vr = min(0.0, (v[i, 0] - vs[j, 0]) * r0 + (v[i, 1] - vs[j, 1]) * r1
             + (v[i, 2] - vs[j, 2]) * r2)
    # Monaghan viscosity, branch-free: zero unless approaching (vr < 0)
    mu = vr * inv_h / (rr * inv_h * inv_h + 0.01)
    pi = (-alpha * 0.5 * (csound[i] + cs[j]) * mu + beta * mu * mu) * 2.0 / (rho[i] + rhos[j])
    return r0, r1, r2, fw, pi


@njit(cache=True, inline="always")
def _pair_term(i, x, v, h, rho, srho2, csound, j, xs, vs, hs, rhos, ss, cs, alpha, beta,
               wi, wj):
    """(wi sigma_i/rho_i^2 + wj sigma_j/rho_j^2 - Pi_ij I) . grad_i W_ij (m^4/(kg s^2)):
    times m_j the acceleration of target i due to source j, times -m_i that of j on
    i's behalf (the term is antisymmetric in the pair); zero outside the support.
    wi = wj = 1 is the mass form; wi = m_i/m_j, wj = m_j/m_i the volume form
    (`_form_weights`). Indices, not row views, are passed: a view per pair costs more
    than the pair."""
    r0, r1, r2, fw, pi = _pair_kinematics(i, x, v, h, rho, csound, j, xs, vs, hs, rhos, cs,
                                          alpha, beta)
    t0 = srho2[i, 0] + ss[j, 0] - pi
    t1 = srho2[i, 1] + ss[j, 1] - pi
    t2 = srho2[i, 2] + ss[j, 2] - pi
    t3 = srho2[i, 3] + ss[j, 3]
    t4 = srho2[i, 4] + ss[j, 4]
    t5 = srho2[i, 5] + ss[j, 5]
    if wi != 1.0:
        # the volume form's share on top of the mass form's sum (kept as it was, so a
        # mass-form run rounds as before)
        ai = wi - 1.0
        aj = wj - 1.0
        t0 += ai * srho2[i, 0] + aj * ss[j, 0]
        t1 += ai * srho2[i, 1] + aj * ss[j, 1]
        t2 += ai * srho2[i, 2] + aj * ss[j, 2]
        t3 += ai * srho2[i, 3] + aj * ss[j, 3]
        t4 += ai * srho2[i, 4] + aj * ss[j, 4]
        t5 += ai * srho2[i, 5] + aj * ss[j, 5]
    # Voigt (xx, yy, zz, xy, yz, zx) times r, weighted by F
    return (fw * (t0 * r0 + t3 * r1 + t5 * r2), fw * (t3 * r0 + t1 * r1 + t4 * r2),
            fw * (t5 * r0 + t4 * r1 + t2 * r2))


@njit(cache=True, inline="always")
def _pair_term_consistent(i, x, v, h, rho, csound, sbw, wv, j, xs, vs, hs, rhos, cs, sbws, wvs,
                          alpha, beta):
    """The energy-consistent form's pair term (m^4/(kg s^2)), used as `_pair_term`'s:
    (w_j S_i + w_i S_j - Pi_ij I) . grad_i W_ij with S = sigma B V / m (sbw, row-major)
    and w = V / m (wv), so that times m_j it is V_i V_j (sigma_i B_i + sigma_j B_j)
    . grad_i W_ij / m_i: minus the derivative of sum_k V_k sigma_k : L_k with respect to
    v_i, L_k the corrected velocity gradient (B_k its correction) summed with these V and
    this grad W. The viscosity is the other forms' own."""
    r0, r1, r2, fw, pi = _pair_kinematics(i, x, v, h, rho, csound, j, xs, vs, hs, rhos, cs,
                                          alpha, beta)
    wi = wv[i]
    wj = wvs[j]
    a0 = (wj * (sbw[i, 0] * r0 + sbw[i, 1] * r1 + sbw[i, 2] * r2)
          + wi * (sbws[j, 0] * r0 + sbws[j, 1] * r1 + sbws[j, 2] * r2) - pi * r0)
    a1 = (wj * (sbw[i, 3] * r0 + sbw[i, 4] * r1 + sbw[i, 5] * r2)
          + wi * (sbws[j, 3] * r0 + sbws[j, 4] * r1 + sbws[j, 5] * r2) - pi * r1)
    a2 = (wj * (sbw[i, 6] * r0 + sbw[i, 7] * r1 + sbw[i, 8] * r2)
          + wi * (sbws[j, 6] * r0 + sbws[j, 7] * r1 + sbws[j, 8] * r2) - pi * r2)
    return fw * a0, fw * a1, fw * a2


@njit(cache=True, inline="always")
def _form_weights(volume, mi, mj):
    """Stress weights (wi, wj) of the pair term: the mass form (1, 1), or the volume
    form's (m_i/m_j, m_j/m_i), which makes the pair force (V_i^2 sigma_i + V_j^2 sigma_j)
    . grad W (Hu & Adams 2006; defaults.toml `momentum_form`). Equal masses give (1, 1)
    either way, so a one-density specimen is the same under both."""
    if volume and mi != mj:
        return mi / mj, mj / mi
    return 1.0, 1.0


@njit(cache=True, inline="always")
def _pair_art(i, j, x, h, dp, rstress, n_exp, wi, wj):
    """f_ij^n (wi R_i + wj R_j) . grad_i W_ij of the pair (i, j) (m/s^2 per kg of source
    mass): times m_j the artificial-stress acceleration of i, times -m_i that of j.
    dp: the particles' current spacing (m). Both particles from the same arrays.
    (wi, wj): the stress term's weights (`_form_weights`). R is linear in the stress, so
    its pair term is a stiffness of eps times the stress term's wherever a particle is in
    tension; under the volume form with mass-form weights here it was the mass form's
    mismatch again, and the bone-marrow mix's marrow grew a pair mode from it (about
    +6 per ms in KE; benchmarks/indent_marrow_growth.py)."""
    r0 = x[i, 0] - x[j, 0]
    r1 = x[i, 1] - x[j, 1]
    r2 = x[i, 2] - x[j, 2]
    inv_h = 2.0 / (h[i] + h[j])
    q = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2) * inv_h
    qd = 0.5 * (dp[i] + dp[j]) * inv_h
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
    fw = f * dw_dr_over_r_momentum(q, inv_h)
    if wi != 1.0:
        t0 = wi * rstress[i, 0] + wj * rstress[j, 0]
        t1 = wi * rstress[i, 1] + wj * rstress[j, 1]
        t2 = wi * rstress[i, 2] + wj * rstress[j, 2]
        t3 = wi * rstress[i, 3] + wj * rstress[j, 3]
        t4 = wi * rstress[i, 4] + wj * rstress[j, 4]
        t5 = wi * rstress[i, 5] + wj * rstress[j, 5]
    else:
        t0 = rstress[i, 0] + rstress[j, 0]
        t1 = rstress[i, 1] + rstress[j, 1]
        t2 = rstress[i, 2] + rstress[j, 2]
        t3 = rstress[i, 3] + rstress[j, 3]
        t4 = rstress[i, 4] + rstress[j, 4]
        t5 = rstress[i, 5] + rstress[j, 5]
    return (fw * (t0 * r0 + t3 * r1 + t5 * r2), fw * (t3 * r0 + t1 * r1 + t4 * r2),
            fw * (t5 * r0 + t4 * r1 + t2 * r2))


@njit(cache=True, parallel=True)
def _merge_overflow(chunk_lo, chunk_top, off, ov, out, ncol):
    """Add every chunk's overflow rows (written past its end) into out, in chunk order."""
    nch = chunk_lo.shape[0] - 1
    for c in prange(nch):
        lo, hi = chunk_lo[c], chunk_lo[c + 1]
        for c2 in range(c):
            a = max(lo, chunk_lo[c2 + 1])
            b = min(hi, chunk_top[c2])
            base = off[c2] - chunk_lo[c2 + 1]
            for i in range(a, b):
                for col in range(ncol):
                    out[i, col] += ov[base + i, col]


@njit(cache=True, parallel=True)
def _merge_rows(chunk_lo, chunk_top, off, buf, n, out, ncol):
    """out[i] = buf[i] plus every earlier chunk's overflow rows for i (buf[n + ...]),
    added in chunk order: `_merge_overflow` for a pass that wrote its rows and its
    overflow into one buffer."""
    nch = chunk_lo.shape[0] - 1
    for c in prange(nch):
        lo, hi = chunk_lo[c], chunk_lo[c + 1]
        for i in range(lo, hi):
            for col in range(ncol):
                out[i, col] = buf[i, col]
        for c2 in range(c):
            a = max(lo, chunk_lo[c2 + 1])
            b = min(hi, chunk_top[c2])
            base = n + off[c2] - chunk_lo[c2 + 1]
            for i in range(a, b):
                for col in range(ncol):
                    out[i, col] += buf[base + i, col]


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def _gradient_half(x, v, h, vols, start, index, chunk_lo, off, buf, n, scr, held):
    """The half-list velocity-gradient sums into buf (n + overflow rows, NVG): rows
    0..n-1 the particles', n + off[c].. chunk c's overflow rows. scr (chunks, 8, row
    length): per-chunk scratch of a row's pair geometry. held: as `gradient_sums`'.

    Two loops per row: the first computes each pair's geometry and kinematics (no
    reduction, no scatter, so it vectorises and gives what the scalar loop gives);
    the second accumulates into i and scatters into j in list order, as before. One
    buffer for rows and overflow (a row index, not a choice of array, per pair) and
    the split made the pass ~1.4x faster at 32^3 (1 thread), the sums bit for bit
    the same."""
    nch = chunk_lo.shape[0] - 1
    for c in prange(nch):
        lo, hi = chunk_lo[c], chunk_lo[c + 1]
        for i in range(lo, hi):
            for col in range(NVG):
                buf[i, col] = 0.0
        for r in range(n + off[c], n + off[c + 1]):
            for col in range(NVG):
                buf[r, col] = 0.0
        base = n + off[c] - hi
        s = scr[c]
        for i in range(lo, hi):
            xi0, xi1, xi2 = x[i, 0], x[i, 1], x[i, 2]
            vi0, vi1, vi2 = v[i, 0], v[i, 1], v[i, 2]
            hi_ = h[i]
            vi = vols[i]
            k0 = start[i]
            m = start[i + 1] - k0
            for kk in range(m):
                j = index[k0 + kk]
                r0 = xi0 - x[j, 0]
                r1 = xi1 - x[j, 1]
                r2 = xi2 - x[j, 2]
                inv_h = 2.0 / (hi_ + h[j])
                q = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2) * inv_h
                if held is None:
                    f = -dw_dr_over_r_inv(q, inv_h)
                else:
                    f = -dw_dr_over_r_momentum(q, inv_h)
                s[0, kk] = r0
                s[1, kk] = r1
                s[2, kk] = r2
                s[3, kk] = (vi0 - v[j, 0]) * f
                s[4, kk] = (vi1 - v[j, 1]) * f
                s[5, kk] = (vi2 - v[j, 2]) * f
                s[6, kk] = f
                s[7, kk] = vols[j]
            l00 = l01 = l02 = l10 = l11 = l12 = l20 = l21 = l22 = 0.0
            m00 = m11 = m22 = m01 = m12 = m20 = 0.0
            for kk in range(m):
                j = index[k0 + kk]
                r0 = s[0, kk]
                r1 = s[1, kk]
                r2 = s[2, kk]
                u0 = s[3, kk]
                u1 = s[4, kk]
                u2 = s[5, kk]
                f = s[6, kk]
                vj = s[7, kk]
                # the pair's products, the same for both sides up to the source volume:
                # (v_j - v_i) (x) grad_j W = (v_i - v_j) (x) grad_i W
                p00 = u0 * r0
                p01 = u0 * r1
                p02 = u0 * r2
                p10 = u1 * r0
                p11 = u1 * r1
                p12 = u1 * r2
                p20 = u2 * r0
                p21 = u2 * r1
                p22 = u2 * r2
                q00 = f * r0 * r0
                q11 = f * r1 * r1
                q22 = f * r2 * r2
                q01 = f * r0 * r1
                q12 = f * r1 * r2
                q20 = f * r2 * r0
                l00 += vj * p00
                l01 += vj * p01
                l02 += vj * p02
                l10 += vj * p10
                l11 += vj * p11
                l12 += vj * p12
                l20 += vj * p20
                l21 += vj * p21
                l22 += vj * p22
                m00 += vj * q00
                m11 += vj * q11
                m22 += vj * q22
                m01 += vj * q01
                m12 += vj * q12
                m20 += vj * q20
                row = j if j < hi else base + j
                buf[row, 0] += vi * p00
                buf[row, 1] += vi * p01
                buf[row, 2] += vi * p02
                buf[row, 3] += vi * p10
                buf[row, 4] += vi * p11
                buf[row, 5] += vi * p12
                buf[row, 6] += vi * p20
                buf[row, 7] += vi * p21
                buf[row, 8] += vi * p22
                buf[row, 9] += vi * q00
                buf[row, 10] += vi * q11
                buf[row, 11] += vi * q22
                buf[row, 12] += vi * q01
                buf[row, 13] += vi * q12
                buf[row, 14] += vi * q20
            buf[i, 0] += l00
            buf[i, 1] += l01
            buf[i, 2] += l02
            buf[i, 3] += l10
            buf[i, 4] += l11
            buf[i, 5] += l12
            buf[i, 6] += l20
            buf[i, 7] += l21
            buf[i, 8] += l22
            buf[i, 9] += m00
            buf[i, 10] += m11
            buf[i, 11] += m22
            buf[i, 12] += m01
            buf[i, 13] += m12
            buf[i, 14] += m20


def gradient_pairs(x, v, h, vols, nl, out, held=False):
    """Raw velocity-gradient and moment sums (out (n, NVG), overwritten) over the real
    neighbours of the half list `nl` (neighbours.NeighbourList), each pair once;
    vols = m / rho (m^3). The wall ghosts are added after by `gradient_sums`.
    held: the momentum equation's kernel gradient (`gradient_sums`; the consistent
    form), else the kernel's own."""
    n = x.shape[0]
    buf, scr = nl.gradient_buffers(NVG)
    _gradient_half(x, v, h, vols, nl.start, nl.index, nl.chunk_lo, nl.overflow_off, buf, n, scr,
                   True if held else None)
    _merge_rows(nl.chunk_lo, nl.chunk_top, nl.overflow_off, buf, n, out, NVG)


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def _accelerations_half(x, v, mass, rho, h, dp, srho2, rstress, has_r, csound, start, index,
                        chunk_lo, chunk_top, off, alpha, beta, art, n_exp, volume, sbw, wv, ov,
                        acc):
    nch = chunk_lo.shape[0] - 1
    for c in prange(nch):
        lo, hi = chunk_lo[c], chunk_lo[c + 1]
        for i in range(lo, hi):
            acc[i, 0] = 0.0
            acc[i, 1] = 0.0
            acc[i, 2] = 0.0
        for r in range(off[c], off[c + 1]):
            ov[r, 0] = 0.0
            ov[r, 1] = 0.0
            ov[r, 2] = 0.0
        base = off[c] - hi
        for i in range(lo, hi):
            a0 = a1 = a2 = 0.0
            mi = mass[i]
            ri = has_r[i]
            for k in range(start[i], start[i + 1]):
                j = index[k]
                mj = mass[j]
                # sbw None (the mass and volume forms) is pruned at compile time
                if sbw is None:
                    wi, wj = _form_weights(volume, mi, mj)
                    g0, g1, g2 = _pair_term(i, x, v, h, rho, srho2, csound, j, x, v, h, rho,
                                            srho2, csound, alpha, beta, wi, wj)
                else:
                    # the artificial stress keeps the mass form's weights
                    wi = wj = 1.0
                    g0, g1, g2 = _pair_term_consistent(i, x, v, h, rho, csound, sbw, wv, j, x,
                                                       v, h, rho, csound, sbw, wv, alpha, beta)
                if art and (ri or has_r[j]):
                    d0, d1, d2 = _pair_art(i, j, x, h, dp, rstress, n_exp, wi, wj)
                    g0 += d0
                    g1 += d1
                    g2 += d2
                a0 += mj * g0
                a1 += mj * g1
                a2 += mj * g2
                # reaction on j: grad_j W = -grad_i W, with the source mass m_i
                if j < hi:
                    acc[j, 0] -= mi * g0
                    acc[j, 1] -= mi * g1
                    acc[j, 2] -= mi * g2
                else:
                    ov[base + j, 0] -= mi * g0
                    ov[base + j, 1] -= mi * g1
                    ov[base + j, 2] -= mi * g2
            acc[i, 0] += a0
            acc[i, 1] += a1
            acc[i, 2] += a2


def spacing(dx0, h, h0):
    """The particles' current spacing (m): the initial one dx0 scaled as h, which
    follows the density (h = h0 (rho0 / rho)^(1/3)); `accelerations`' dp."""
    return dx0 * (h / h0)


def accelerations(x, v, mass, rho, h, dp, srho2, rstress, has_r, csound, nl, alpha, beta,
                  n_exp, acc, volume=False, consistent=None):
    """Write the SPH acceleration (n, 3, m/s^2) from stress, viscosity and (where a
    particle of the pair carries one, has_r) the artificial stress, over the real
    neighbours of the half list `nl`, each pair once and to both sides, so linear
    momentum is kept pair by pair. dp (n,): the particles' current spacing (m),
    dx0 h / h0 (`spacing`), the artificial stress's f = 1 distance; srho2, rstress
    (n, 6): sigma / rho^2 and R / rho^2 (Voigt); csound (n,) m/s; n_exp: the
    artificial-stress exponent; volume: the
    multi-phase form between particles of unequal mass (`_form_weights`); consistent:
    None, or the energy-consistent form's rows (sbw, wv) from `consistent_rows`, whose
    pair term (`_pair_term_consistent`) then replaces the stress term (srho2 unused)."""
    art = bool(has_r.any())
    sbw, wv = (None, None) if consistent is None else consistent
    _accelerations_half(x, v, mass, rho, h, dp, srho2, rstress, has_r, csound, nl.start,
                        nl.index, nl.chunk_lo, nl.chunk_top, nl.overflow_off, alpha, beta, art,
                        n_exp, bool(volume), sbw, wv, nl.overflow, acc)
    _merge_overflow(nl.chunk_lo, nl.chunk_top, nl.overflow_off, nl.overflow, acc, 3)


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def _ghost_accelerations(x, v, mass, rho, h, srho2, csound, xg, vg, mg, rhog, hg, sg, cg,
                         wall_of, rows, start, index, alpha, beta, volume, out, sbw, wv, sbwg,
                         wvg, wall2, wall3, wn):
    """Acceleration (m/s^2) of each real particle of `rows` (those with ghost
    neighbours) due to the ghosts of each wall: out (n, nwall, 3), those rows
    overwritten (the others stay zero from the last neighbour build). Stress and
    viscosity only: the artificial stress of a ghost pair would only matter for a
    specimen pulled off a wall.

    sbw not None: the energy-consistent form's pair term, with the particles' rows (sbw,
    wv) and the ghosts' (sbwg, wvg: ghosts.mirror_consistent), and the edge and corner
    ghosts (mirrored across wall_of, wall2 and wall3 >= 0, the walls' inward normals wn):
    such a ghost's push is shared out along those walls' normals (the rest, along their
    common edge, to wall_of), so each wall's friction sees its own normal push."""
    nw = out.shape[1]
    for r in prange(rows.shape[0]):
        i = rows[r]
        for wl in range(nw):
            out[i, wl, 0] = 0.0
            out[i, wl, 1] = 0.0
            out[i, wl, 2] = 0.0
        for k in range(start[i], start[i + 1]):
            j = index[k]
            mj = mg[j]
            # sbw None (the mass and volume forms) is pruned at compile time
            if sbw is None:
                wi, wj = _form_weights(volume, mass[i], mj)
                c0, c1, c2 = _pair_term(i, x, v, h, rho, srho2, csound, j, xg, vg, hg, rhog, sg,
                                        cg, alpha, beta, wi, wj)
                wl = wall_of[j]
                out[i, wl, 0] += mj * c0
                out[i, wl, 1] += mj * c1
                out[i, wl, 2] += mj * c2
            else:
                c0, c1, c2 = _pair_term_consistent(i, x, v, h, rho, csound, sbw, wv, j, xg, vg,
                                                   hg, rhog, cg, sbwg, wvg, alpha, beta)
                f0, f1, f2 = mj * c0, mj * c1, mj * c2
                for wk in (wall2[j], wall3[j]):
                    if wk >= 0:
                        pn = f0 * wn[wk, 0] + f1 * wn[wk, 1] + f2 * wn[wk, 2]
                        out[i, wk, 0] += pn * wn[wk, 0]
                        out[i, wk, 1] += pn * wn[wk, 1]
                        out[i, wk, 2] += pn * wn[wk, 2]
                        f0 -= pn * wn[wk, 0]
                        f1 -= pn * wn[wk, 1]
                        f2 -= pn * wn[wk, 2]
                wl = wall_of[j]
                out[i, wl, 0] += f0
                out[i, wl, 1] += f1
                out[i, wl, 2] += f2


def ghost_accelerations(x, v, mass, rho, h, srho2, csound, xg, vg, mg, rhog, hg, sg, cg,
                        wall_of, rows, start, index, alpha, beta, volume, out, consistent=None):
    """`_ghost_accelerations` (its doc); consistent: None, or the energy-consistent
    form's (sbw, wv, sbwg, wvg, wall2, wall3, wn)."""
    consistent_args = (None,) * 7 if consistent is None else consistent
    _ghost_accelerations(x, v, mass, rho, h, srho2, csound, xg, vg, mg, rhog, hg, sg, cg,
                         wall_of, rows, start, index, alpha, beta, volume, out, *consistent_args)
