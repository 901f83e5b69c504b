"""Compiled stress updates for every material model, on one packed layout.

All functions are numba `njit(cache=True)` and callable from other numba code (the
SPH solver calls `update_point` per particle inside its parallel loops). Strain
increments are small-strain (rate-form) increments in the frame in which the
stress is given; objectivity (Jaumann rotation) is the caller's business.

Crushable foam (Deshpande-Fleck form, isotropic hardening):
    yield   F = sqrt(q^2 + alpha^2 p^2) - B,  B = sigma_c(ebar) sqrt(1 + (alpha/3)^2)
    flow    G = sqrt(q^2 + beta^2 p^2)
with p = -tr(sigma)/3 (compression positive) and q the von Mises stress.
Backward-Euler return map: with mu = dlambda / G at the end of the step the
deviator and pressure scale, q = q_tr / (1 + 3 G mu), p = p_tr / (1 + K beta^2 mu);
the plastic work sigma : deps_p = mu (q^2 + beta^2 p^2) = sigma_c debar, and on the
surface sigma_c = S / c with S = sqrt(q^2 + alpha^2 p^2), c = sqrt(1 + alpha^2/9),
so debar(mu) is explicit and the single unknown mu solves
    r(mu) = S(mu) - c sigma_c(ebar_n + debar(mu)) = 0
by safeguarded Newton inside a bisection bracket (r(0) > 0, r -> -B < 0).
"""
from __future__ import annotations

import math

from numba import njit, prange

from .layout import (CRUSHABLE_FOAM, P_ALPHA, P_BETA, P_EFAIL, P_G,
                     P_HKIN, P_K, P_SY, P_TCUT, PLASTIC_KINEMATIC, S_BACK, S_EBAR,
                     S_FAILED, S_WP, ST_ELASTIC, ST_FAILED, ST_NOT_CONVERGED,
                     ST_PLASTIC)

_REL_TOL = 1e-13
_MAX_ITER = 200


@njit(cache=True)
def hardening_eval(ceps, csig, n, ebar):
    """Yield stress (Pa) and slope d sigma / d ebar (Pa) of a tabulated curve at `ebar`.

    Constant below the first point, linear in between, last-slope extrapolation above."""
    if n == 1 or ebar <= ceps[0]:
        return csig[0], 0.0
    if ebar >= ceps[n - 1]:
        slope = (csig[n - 1] - csig[n - 2]) / (ceps[n - 1] - ceps[n - 2])
        return csig[n - 1] + slope * (ebar - ceps[n - 1]), slope
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if ceps[mid] <= ebar:
            lo = mid
        else:
            hi = mid
    slope = (csig[hi] - csig[lo]) / (ceps[hi] - ceps[lo])
    return csig[lo] + slope * (ebar - ceps[lo]), slope


@njit(cache=True)
def elastic_trial(par, sig, deps, out):
    """out = sig + C : deps (isotropic hypo-elastic increment)."""
    K = par[P_K]
    G = par[P_G]
    tr = deps[0] + deps[1] + deps[2]
    for i in range(3):
        out[i] = sig[i] + 2.0 * G * (deps[i] - tr / 3.0) + K * tr
    for i in range(3, 6):
        out[i] = sig[i] + 2.0 * G * deps[i]


@njit(cache=True)
def pressure_and_mises(s):
    """Pressure p = -tr/3 (Pa) and von Mises stress q (Pa) of a Voigt stress."""
    p = -(s[0] + s[1] + s[2]) / 3.0
    d0 = s[0] + p
    d1 = s[1] + p
    d2 = s[2] + p
    j2x2 = d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * (s[3] * s[3] + s[4] * s[4] + s[5] * s[5])
    return p, math.sqrt(1.5 * j2x2)


@njit(cache=True)
def _foam_residual(mu, q_tr, p_tr, G, K, a2, b2, c, ebar_n, ceps, csig, n):
    """r(mu), dr/dmu and the end-of-step q, p, debar, sigma_c (see module docstring)."""
    dq_den = 1.0 + 3.0 * G * mu
    dp_den = 1.0 + K * b2 * mu
    q = q_tr / dq_den
    p = p_tr / dp_den
    dq = -3.0 * G * q / dq_den
    dp = -K * b2 * p / dp_den
    S = math.sqrt(q * q + a2 * p * p)
    dS = (q * dq + a2 * p * dp) / S
    W = q * q + b2 * p * p
    dW = 2.0 * q * dq + 2.0 * b2 * p * dp
    de = c * mu * W / S
    dde = c * (W / S + mu * dW / S - mu * W * dS / (S * S))
    sc, h = hardening_eval(ceps, csig, n, ebar_n + de)
    r = S - c * sc
    dr = dS - c * h * dde
    return r, dr, q, p, de, sc


@njit(cache=True)
def foam_update(par, ceps, csig, n, sig, deps, st, out):
    """Crushable-foam stress update of one point; returns a status code."""
    elastic_trial(par, sig, deps, out)
    G = par[P_G]
    K = par[P_K]
    a = par[P_ALPHA]
    b = par[P_BETA]
    a2 = a * a
    b2 = b * b
    c = math.sqrt(1.0 + a2 / 9.0)
    p_tr, q_tr = pressure_and_mises(out)
    ebar_n = st[S_EBAR]
    sc_n, _ = hardening_eval(ceps, csig, n, ebar_n)
    S_tr = math.sqrt(q_tr * q_tr + a2 * p_tr * p_tr)
    status = ST_ELASTIC
    if S_tr > c * sc_n * (1.0 + _REL_TOL):
        status = ST_PLASTIC
        B_ref = c * sc_n
        lo = 0.0
        hi = -1.0
        mu = 0.0
        r, dr, q, p, de, sc = _foam_residual(mu, q_tr, p_tr, G, K, a2, b2, c, ebar_n,
                                             ceps, csig, n)
        converged = False
        for _ in range(_MAX_ITER):
            if r > 0.0:
                lo = mu
            else:
                hi = mu
            if abs(r) <= _REL_TOL * B_ref:
                converged = True
                break
            if hi > 0.0 and (hi - lo) <= 1e-15 * hi:
                converged = True
                break
            step_ok = dr < 0.0
            trial = mu - r / dr if step_ok else -1.0
            if hi < 0.0:
                # No upper bracket yet: take Newton if it moves forward, else expand.
                if not (step_ok and trial > lo):
                    trial = 2.0 * lo + S_tr / (3.0 * G + K * b2 + 1e-300)
            elif not (step_ok and lo < trial < hi):
                trial = 0.5 * (lo + hi)
            mu = trial
            r, dr, q, p, de, sc = _foam_residual(mu, q_tr, p_tr, G, K, a2, b2, c, ebar_n,
                                                 ceps, csig, n)
        if not converged:
            status = ST_NOT_CONVERGED
        # Scale the trial deviator and pressure onto the surface.
        fq = 1.0 / (1.0 + 3.0 * G * mu)
        for i in range(3):
            out[i] = (out[i] + p_tr) * fq - p
        for i in range(3, 6):
            out[i] = out[i] * fq
        st[S_EBAR] = ebar_n + de
        st[S_WP] += de * sc
    tcut = par[P_TCUT]
    if tcut > 0.0:
        pm = -(out[0] + out[1] + out[2]) / 3.0
        if -pm > tcut:
            shift = -pm - tcut
            for i in range(3):
                out[i] -= shift
    return status


@njit(cache=True)
def _shifted_deviator(sig, p, st, i):
    """Component i of the deviator of sig minus the back-stress (Pa)."""
    return sig[i] + (p if i < 3 else 0.0) - st[S_BACK + i]


@njit(cache=True)
def _shifted_mises(sig, st):
    """Pressure (Pa) and von Mises norm (Pa) of the stress relative to the back-stress."""
    p = -(sig[0] + sig[1] + sig[2]) / 3.0
    acc = 0.0
    for i in range(6):
        x = _shifted_deviator(sig, p, st, i)
        acc += x * x if i < 3 else 2.0 * x * x
    return p, math.sqrt(1.5 * acc)


@njit(cache=True)
def kinematic_update(par, sig, deps, st, out):
    """Plastic-kinematic (von Mises, linear kinematic hardening, failure strain) update."""
    if st[S_FAILED] > 0.0:
        for i in range(6):
            out[i] = 0.0
        return ST_FAILED
    elastic_trial(par, sig, deps, out)
    G = par[P_G]
    H = par[P_HKIN]
    p, qx = _shifted_mises(out, st)
    f = qx - par[P_SY]
    if f <= _REL_TOL * par[P_SY]:
        return ST_ELASTIC
    dgam = f / (3.0 * G + H)
    wp = 0.0
    for i in range(6):
        nrm = _shifted_deviator(out, p, st, i) / qx
        out[i] -= 3.0 * G * dgam * nrm
        st[S_BACK + i] += H * dgam * nrm
        w = 1.0 if i < 3 else 2.0
        wp += w * out[i] * 1.5 * dgam * nrm
    st[S_EBAR] += dgam
    st[S_WP] += wp
    efail = par[P_EFAIL]
    if efail > 0.0 and st[S_EBAR] >= efail:
        st[S_FAILED] = 1.0
        for i in range(6):
            out[i] = 0.0
        return ST_FAILED
    return ST_PLASTIC


@njit(cache=True)
def update_point(kind, par, ceps, csig, n, sig, deps, st, out):
    """Stress update of one material point of any kind: writes `out`, updates `st`.

    kind: model code (layout); par: parameter row; ceps/csig/n: hardening table;
    sig: stress at the start (Pa, Voigt); deps: strain increment (tensorial Voigt);
    st: state row (NSTATE), updated in place. Returns a status code."""
    if kind == CRUSHABLE_FOAM:
        return foam_update(par, ceps, csig, n, sig, deps, st, out)
    if kind == PLASTIC_KINEMATIC:
        return kinematic_update(par, sig, deps, st, out)
    elastic_trial(par, sig, deps, out)
    return ST_ELASTIC


@njit(cache=True, parallel=True)
def update_points(kinds, par, ceps, csig, cn, mat_id, sig, deps, state, out, status):
    """Stress update of many points in parallel (material table arrays, see MaterialTable)."""
    npt = sig.shape[0]
    for i in prange(npt):
        m = mat_id[i]
        status[i] = update_point(kinds[m], par[m], ceps[m], csig[m], cn[m], sig[i],
                                 deps[i], state[i], out[i])


@njit(cache=True)
def yield_function(kind, par, ceps, csig, n, sig, st):
    """Yield function value (Pa; <= 0 inside) of a stress for foam and kinematic kinds."""
    p, q = pressure_and_mises(sig)
    if kind == CRUSHABLE_FOAM:
        a = par[P_ALPHA]
        c = math.sqrt(1.0 + a * a / 9.0)
        sc, _ = hardening_eval(ceps, csig, n, st[S_EBAR])
        return math.sqrt(q * q + a * a * p * p) - c * sc
    if kind == PLASTIC_KINEMATIC:
        return _shifted_mises(sig, st)[1] - par[P_SY]
    return -1.0

