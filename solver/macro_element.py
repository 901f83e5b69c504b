"""Macro-element of the rigid cage on the two-density foam sandwich (numba kernel).

The form geotechnics uses for a rigid footing on a crushable bed (Nova & Montrasio
1991; Cremer, Pecker & Davenne 2001; Houlsby & Cassidy 2002): the loads the cage puts
on the foam at its bottom-face centre and their conjugate displacements, an elastic
part, a yield surface in load space that hardens with plastic displacement, and a
flow rule. Here the footprint's resistance is carried by four quarter-footings
(patches, solver/macro_layout.py) at (+/-e, +/-e_y); each patch hardens on the
backbone of its own foam, so the sandwich's centre of resistance moves with the
difference of the two halves' hardening: the cage tilts into the weak half while it
is softer and levels off when the weak half densifies enough to catch up.

Kinematics (finite rotation): R = exp(rotation vector) of the cage pose; the
compression under patch j at body point (x_j, y_j) is the vertical drop of that point,
d_j = w + x_j s_y - y_j s_x, with w = -z the subsidence of the bottom-face centre,
s_y = -R[2,0], s_x = R[2,1] (the exact sines of the tilts for a tilt in one plane).

Elastic energy (the V-M coupling follows from the halves' different stiffness):

    psi = sum_j 1/2 k_j <d_j - kappa_j>^2 + 1/2 K_c (sy_p^2 + sx_p^2)
          + 1/2 K_h [(u_x - slip_x - D sy_p)^2 + (u_y - slip_y + D sx_p)^2]
          + 1/2 K_t (r_z - slip_t)^2

kappa_j the patch's plastic settlement (crushing only grows), sy_p and sx_p the plastic
tilts (least-squares plane through the kappa_j), D the depth of the plastic centre of
rotation below the bottom face (the non-associated lateral part of the flow: a tilt
about a point below the cage drags its bottom centre sideways) and K_c a kinematic
hardening of plastic tilt (the foam's shear between unequally crushed regions).

Yield surface, one plane per patch in load space: X_j <= Q_j(kappa_j), X_j = -dpsi /
dkappa_j the load driving patch j (its vertical load plus its shares of the tilt
hardening and of the lateral load about the centre of rotation); Q_j is a quarter of
the backbone Q(k) = Q0 + Q1 (1 - exp(-k / K1)) + KP k of its foam (mixed with the
other foam's by chi, the sandwich's load sharing across the interface). Flow is
normal to each active plane in kappa (the dissipation sum X_j dkappa_j is >= 0).
Consistency per tick: the active planes' hardening is linearised at the state and
the small symmetric positive-definite system (a diagonal plus the rank-two tilt
coupling) solved in closed form by Sherman-Morrison-Woodbury, with the active set
updated (at most 2 NPATCH passes) and one corrector pass. Lateral and torsional
loads are capped by Coulomb friction mu V (radius r_t for torsion).

Wrench reported: the foam's on the cage at its bottom-face centre, world axes
(solver/specimen.py): +Fz when the foam is compressed.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from solver.macro_layout import (B_K, B_K1, B_KP, B_Q0, B_Q1, FOAM0, NFOAM, NPATCH,
                                 P_DEPTH, P_KC, P_KH, P_KT, P_LEVER, P_LEVER_Y, P_MIX, P_MU,
                                 P_RT, P_SIDE, PATCH_FOAM, PATCH_SX, PATCH_SY, S_DISS,
                                 S_KAPPA, S_POSE, S_SLIP, S_TSLIP, W_ACT, W_CX, W_CY, W_D,
                                 W_DG, W_DK, W_DQ, W_K, W_KAP, W_R, W_V, W_X)

_SX = np.array(PATCH_SX)
_SY = np.array(PATCH_SY)
_FOAM = np.array(PATCH_FOAM, dtype=np.int64)
# _wrench's per-patch lever factors are a sign times one quotient: exact only for +/-1
if not (np.all(np.abs(_SX) == 1.0) and np.all(np.abs(_SY) == 1.0)
        and set(PATCH_FOAM) <= {0, 1}):
    raise ValueError("solver/macro_layout.py: PATCH_SX, PATCH_SY must be +/-1 and "
                     f"PATCH_FOAM 0 or 1 (got {PATCH_SX}, {PATCH_SY}, {PATCH_FOAM})")
#: Relative yield residual below which a patch counts as on its surface.
_TOL = 1e-10
_PASSES = 2 * NPATCH
#: Relative yield residual above which the corrector pass runs.
_CORRECT = 1e-6


@njit(cache=True, inline="always")
def backbone(mpar, m, kappa, po=0):
    """(Q N, dQ/dkappa N/m) of foam m's backbone at plastic settlement kappa (m), whole
    footprint, mixed with the other foam's by chi (parameters from mpar[po])."""
    q = 0.0
    dq = 0.0
    chi = mpar[po + P_MIX]
    for f in range(2):
        b = FOAM0 + f * NFOAM
        wgt = 1.0 - chi if f == m else chi
        if wgt == 0.0:
            continue        # no share (chi = 0: CF-Issa's set): skip its exp, same sums
        e = math.exp(-kappa / mpar[po + b + B_K1])
        q += wgt * (mpar[po + b + B_Q0] + mpar[po + b + B_Q1] * (1.0 - e)
                    + mpar[po + b + B_KP] * kappa)
        dq += wgt * (mpar[po + b + B_Q1] / mpar[po + b + B_K1] * e + mpar[po + b + B_KP])
    return q, dq


@njit(cache=True, inline="always")
def elastic_stiffness(mpar, m, po=0):
    """Vertical elastic stiffness (N/m) of the whole footprint on foam m, mixed by chi
    (parameters from mpar[po])."""
    chi = mpar[po + P_MIX]
    return ((1.0 - chi) * mpar[po + FOAM0 + m * NFOAM + B_K]
            + chi * mpar[po + FOAM0 + (1 - m) * NFOAM + B_K])


@njit(cache=True, inline="always")
def _backbone_floor(mpar, m, kappa, po):
    """A lower bound (N) of foam m's backbone Q at kappa >= 0 without its exp:
    1 - exp(-x) >= x / (1 + x) = kappa / (K1 + kappa), x = kappa / K1.

    Only a bound: a patch at or below it is off its surface, so the bound decides
    when its exp is taken, never a number (the gap, about x^2 / 2 of Q1 at small x,
    is far above the rounding of either form; the yield test's 1e-10 tolerance
    covers the rest). Hence one division (kappa / (K1 + kappa), not x / (1 + x)),
    and no term for a foam of weight 0 (chi = 0: CF-Issa's set)."""
    q = 0.0
    chi = mpar[po + P_MIX]
    for f in range(2):
        b = FOAM0 + f * NFOAM
        wgt = 1.0 - chi if f == m else chi
        if wgt == 0.0:
            continue
        q += wgt * (mpar[po + b + B_Q0]
                    + mpar[po + b + B_Q1] * (kappa / (mpar[po + b + B_K1] + kappa))
                    + mpar[po + b + B_KP] * kappa)
    return q


@njit(cache=True, inline="always")
def _yield_residual(mpar, po, state, so, j):
    """Patch j's yield residual R = X - Q / 4 and hardening slope dQ/4 into the W_R and
    W_DQ entries (from its load W_X and trial settlement W_KAP), its active flag W_ACT
    (on its surface and loaded); returns R / max(Q, 1 N) when active, else 0."""
    q, dqj = backbone(mpar, _FOAM[j], state[so + W_KAP + j], po)
    state[so + W_DQ + j] = dqj
    state[so + W_R + j] = state[so + W_X + j] - 0.25 * q
    state[so + W_DQ + j] *= 0.25
    on = state[so + W_R + j] > _TOL * max(q, 1.0) and state[so + W_V + j] > 0.0
    state[so + W_ACT + j] = 1.0 if on else 0.0
    return state[so + W_R + j] / max(q, 1.0) if on else 0.0


@njit(cache=True, inline="always")
def _solve_active(state, so, g):
    """Solve A[act, act] x = r[act] into the W_DK entries (inactive x = 0) and return
    z = (c_y . x, c_x . x), the plastic-tilt increments of the solution (1/m . m).

    A = diag(W_DG) + g (c_y c_y^T + c_x c_x^T), the consistency matrix: a diagonal (each
    patch's hardening slope and, while it is loaded, its elastic stiffness) plus the
    rank-two tilt part, so it is solved in closed form by Sherman-Morrison-Woodbury:
    x = D^-1 (r - g U z), with U = [c_y c_x] and z from the 2 x 2 capacitance system
    (I + g U^T D^-1 U) z = U^T D^-1 r. That matrix is symmetric positive definite with
    eigenvalues >= 1 (g >= 0), so its determinant is >= 1; and z = U^T x exactly,
    which the active-set update uses for A x. An active patch is loaded, so its
    diagonal holds its elastic stiffness and is positive. r, the active flags and the
    diagonal are the W_R, W_ACT and W_DG entries of the model's block at state[so]."""
    s11 = 0.0
    s12 = 0.0
    s22 = 0.0
    b1 = 0.0
    b2 = 0.0
    for a in range(NPATCH):
        if state[so + W_ACT + a] > 0.5:
            inv = 1.0 / state[so + W_DG + a]
            cy = state[so + W_CY + a]
            cx = state[so + W_CX + a]
            s11 += cy * cy * inv
            s12 += cy * cx * inv
            s22 += cx * cx * inv
            t = state[so + W_R + a] * inv
            b1 += cy * t
            b2 += cx * t
    c11 = 1.0 + g * s11
    c12 = g * s12
    c22 = 1.0 + g * s22
    det = c11 * c22 - c12 * c12
    z1 = (c22 * b1 - c12 * b2) / det
    z2 = (c11 * b2 - c12 * b1) / det
    for a in range(NPATCH):
        if state[so + W_ACT + a] > 0.5:
            state[so + W_DK + a] = ((state[so + W_R + a]
                                     - g * (state[so + W_CY + a] * z1 + state[so + W_CX + a] * z2))
                                    / state[so + W_DG + a])
        else:
            state[so + W_DK + a] = 0.0
    return z1, z2


@njit(cache=True, inline="always")
def _plastic_tilts(state, so):
    syp = 0.0
    sxp = 0.0
    for j in range(NPATCH):
        syp += state[so + W_CY + j] * state[so + W_KAP + j]
        sxp += state[so + W_CX + j] * state[so + W_KAP + j]
    return syp, sxp


@njit(cache=True)
def macro_wrench(mpar, state, cp, commit, w):
    """`_wrench` on a parameter vector and a state vector of this model alone."""
    return _wrench(mpar, 0, state, 0, cp, commit, w)


@njit(cache=True, _nrt=False, error_model="numpy")
def _wrench(mpar, po, state, so, cp, commit, w):
    """Foam wrench on the cage (N, N.m; world axes, about its bottom-face centre) for the
    cage pose cp (m, rotation vector rad, relative to the zero-load rest pose); this
    model's parameters start at mpar[po], its state at state[so] (offsets, not views:
    a view costs two atomic reference counts a call, a fifth of a tick).
    Commits crushing, slip and dissipation into `state` when `commit` (its scratch
    entries W_* are overwritten either way). Returns 0, or 2 if the pose or the
    response is not finite (state untouched)."""
    n = NPATCH
    for i in range(6):
        if not math.isfinite(cp[i]):
            # the response check alone misses this: a NaN subsidence fails every
            # contact test, so it would read as out of contact and be committed
            return 2
    # rotation matrix entries used (Rodrigues): the tilt sines and the spin map
    kx, ky, kz = cp[3], cp[4], cp[5]
    th = math.sqrt(kx * kx + ky * ky + kz * kz)
    if th < 1e-12:
        sn, c1 = 1.0, 0.5
    else:
        sn, c1 = math.sin(th) / th, (1.0 - math.cos(th)) / (th * th)
    r00 = 1.0 - c1 * (ky * ky + kz * kz)
    r11 = 1.0 - c1 * (kx * kx + kz * kz)
    r01 = -sn * kz + c1 * kx * ky
    r10 = sn * kz + c1 * kx * ky
    sy = sn * ky - c1 * kx * kz          # -R[2, 0]
    sx = sn * kx + c1 * ky * kz          # R[2, 1]
    wc = -cp[2]
    e = mpar[po + P_LEVER]
    ey = mpar[po + P_LEVER_Y]
    side = mpar[po + P_SIDE]
    kc = mpar[po + P_KC]
    dd = mpar[po + P_DEPTH]
    kh = mpar[po + P_KH]
    g = kc + kh * dd * dd
    # four patches at (+/-e, +/-e_y): sum x^2 = 4 e^2, sum y^2 = 4 e_y^2. The signs are
    # +/-1 (checked on import), so x / (4 e^2) = sign * ((side e) / (4 e^2)) to the bit:
    # two divisions a call, not eight, and each foam's stiffness once, not per patch
    cy1 = (side * e) / (4.0 * e * e)
    cx1 = ey / (4.0 * ey * ey)
    k0 = 0.25 * elastic_stiffness(mpar, 0, po)
    k1 = 0.25 * elastic_stiffness(mpar, 1, po)
    for j in range(n):
        x = _SX[j] * side * e
        y = _SY[j] * ey
        state[so + W_D + j] = wc + x * sy - y * sx
        state[so + W_K + j] = k0 if _FOAM[j] == 0 else k1
        state[so + W_CY + j] = _SX[j] * cy1
        state[so + W_CX + j] = -(_SY[j] * cx1)
        state[so + W_KAP + j] = state[so + S_KAPPA + j]
        state[so + W_DK + j] = 0.0
    slx = state[so + S_SLIP]
    sly = state[so + S_SLIP + 1]
    for it in range(2):
        syp, sxp = _plastic_tilts(state, so)
        hx = kh * (cp[0] - slx - dd * syp)
        hy = kh * (cp[1] - sly + dd * sxp)
        worst = 0.0
        for j in range(n):
            el = state[so + W_D + j] - state[so + W_KAP + j]
            state[so + W_V + j] = state[so + W_K + j] * el if el > 0.0 else 0.0
            xj = (state[so + W_V + j] - state[so + W_CY + j] * (kc * syp - dd * hx)
                  - state[so + W_CX + j] * (kc * sxp + dd * hy))
            state[so + W_X + j] = xj
            # below the backbone's floor the patch is off its surface whatever Q is:
            # its exp waits until a flow solve needs the patch's residual
            if it == 0 and xj <= 0.25 * _backbone_floor(mpar, _FOAM[j], state[so + W_KAP + j],
                                                        po):
                state[so + W_ACT + j] = -1.0
                continue
            worst = max(worst, _yield_residual(mpar, po, state, so, j))
        # the corrector pass only when the linearised hardening left more than a
        # millionth of the load off the surface (the next tick starts from it anyway)
        if worst == 0.0 or (it > 0 and worst < _CORRECT):
            break
        for j in range(n):
            if state[so + W_ACT + j] < -0.5:
                _yield_residual(mpar, po, state, so, j)
        for a in range(n):
            elastic = state[so + W_D + a] - state[so + W_KAP + a] > 0.0
            state[so + W_DG + a] = (state[so + W_DQ + a]
                                    + (state[so + W_K + a] if elastic else 0.0))
        for _ in range(_PASSES):
            z1, z2 = _solve_active(state, so, g)
            changed = False
            for j in range(n):
                if state[so + W_ACT + j] > 0.5 and state[so + W_DK + j] < 0.0:
                    state[so + W_ACT + j] = 0.0
                    changed = True
            if changed:
                continue
            # an inactive patch pushed past its surface by the others' flow joins
            for j in range(n):
                if state[so + W_ACT + j] < 0.5 and state[so + W_V + j] > 0.0:
                    # (A x)_j of an inactive patch (x_j = 0): its rank-two part only
                    res = state[so + W_R + j] - g * (state[so + W_CY + j] * z1
                                                     + state[so + W_CX + j] * z2)
                    if res > _TOL * max(1.0, abs(state[so + W_R + j])):
                        state[so + W_ACT + j] = 1.0
                        changed = True
            if not changed:
                break
        for j in range(n):
            if state[so + W_ACT + j] > 0.5 and state[so + W_DK + j] > 0.0:
                state[so + W_KAP + j] += state[so + W_DK + j]
    # final loads on the committed plastic state
    syp, sxp = _plastic_tilts(state, so)
    hx = kh * (cp[0] - slx - dd * syp)
    hy = kh * (cp[1] - sly + dd * sxp)
    vt = 0.0
    qsy = 0.0
    qsx = 0.0
    diss = 0.0
    for j in range(n):
        el = state[so + W_D + j] - state[so + W_KAP + j]
        state[so + W_V + j] = state[so + W_K + j] * el if el > 0.0 else 0.0
        vt += state[so + W_V + j]
        qsy += state[so + W_V + j] * _SX[j] * side * e
        qsx -= state[so + W_V + j] * _SY[j] * ey
        xj = (state[so + W_V + j] - state[so + W_CY + j] * (kc * syp - dd * hx)
              - state[so + W_CX + j] * (kc * sxp + dd * hy))
        diss += max(xj, 0.0) * (state[so + W_KAP + j] - state[so + S_KAPPA + j])
    # lateral: Coulomb cap mu V on the elastic trial, the excess slips
    cap = mpar[po + P_MU] * vt
    hm = math.sqrt(hx * hx + hy * hy)
    if hm > cap:
        f = cap / hm if hm > 0.0 else 0.0
        nslx = slx + (1.0 - f) * hx / kh
        nsly = sly + (1.0 - f) * hy / kh
        diss += cap * math.sqrt((nslx - slx) ** 2 + (nsly - sly) ** 2)
        slx, sly = nslx, nsly
        hx *= f
        hy *= f
    kt = mpar[po + P_KT]
    tsl = state[so + S_TSLIP]
    t = kt * (cp[5] - tsl)
    tcap = mpar[po + P_MU] * vt * mpar[po + P_RT]
    if abs(t) > tcap:
        nt = tcap if t > 0.0 else -tcap
        ntsl = cp[5] - nt / kt
        diss += tcap * abs(ntsl - tsl)
        tsl = ntsl
        t = nt
    # moments the cage puts on the foam: virtual work of (qsx, qsy) on the world spin
    mx = qsx * r11 - qsy * r10
    my = qsy * r00 - qsx * r01
    w[0] = -hx
    w[1] = -hy
    w[2] = vt
    w[3] = -mx
    w[4] = -my
    w[5] = -t
    for i in range(6):
        if not math.isfinite(w[i]):
            return 2
    if commit:
        for j in range(n):
            state[so + S_KAPPA + j] = state[so + W_KAP + j]
        state[so + S_SLIP] = slx
        state[so + S_SLIP + 1] = sly
        state[so + S_TSLIP] = tsl
        state[so + S_DISS] += diss
        for i in range(6):
            state[so + S_POSE + i] = cp[i]
    return 0


@njit(cache=True, inline="always")
def foam_macro(par, po, state, so, cp, commit, w):
    """The seam's foam entry (solver/codes.py): this model's blocks start at par[po]
    and state[so]."""
    return _wrench(par, po, state, so, cp, commit, w)


# ---------------------------------------------------------------- parameters (host)

import tomllib  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from importlib import resources  # noqa: E402
from pathlib import Path  # noqa: E402

from solver import macro_layout as L  # noqa: E402
from solver.materials.errors import read_toml  # noqa: E402
from solver.errors import SpecimenError  # noqa: E402

#: Calibration file format this version reads and writes.
FORMAT = 1
#: Allowed range of every [parameters] entry (SI, as in the key's unit).
BOUNDS = {
    "weak_stiffness_n_per_m": (1e4, 1e10), "strong_stiffness_n_per_m": (1e4, 1e10),
    "weak_q0_n": (1.0, 1e5), "strong_q0_n": (1.0, 1e5),
    "weak_q1_n": (0.0, 1e5), "strong_q1_n": (0.0, 1e5),
    "weak_k1_m": (1e-6, 0.05), "strong_k1_m": (1e-6, 0.05),
    "weak_kp_n_per_m": (0.0, 1e9), "strong_kp_n_per_m": (0.0, 1e9),
    "lever_m": (1e-4, 0.05), "lever_y_m": (1e-4, 0.05), "mix": (0.0, 0.49),
    "tilt_hardening_nm_per_rad": (0.0, 1e5), "rotation_centre_depth_m": (-0.05, 0.05),
    "lateral_stiffness_n_per_m": (1e3, 1e10), "friction": (0.0, 2.0),
    "torsion_stiffness_nm_per_rad": (1e-3, 1e6), "torsion_radius_m": (1e-4, 0.05),
}
WEAK_SIDES = {"negative_x": -1.0, "positive_x": 1.0}


@dataclass(frozen=True)
class MacroParams:
    """A validated calibration: the packed vector, its provenance and the source file."""

    material: str
    values: dict            # TOML key -> SI value
    weak_side: float        # -1: the 20 PCF half at x < 0
    provenance: dict
    residual: dict
    source: str

    def packed(self) -> np.ndarray:
        mpar = np.zeros(L.NPAR)
        for idx, key in L.PARAM_NAMES.items():
            mpar[idx] = self.values[key]
        mpar[L.P_SIDE] = self.weak_side
        return mpar

    def with_values(self, **changes) -> "MacroParams":
        v = dict(self.values)
        v.update(changes)
        return MacroParams(self.material, v, self.weak_side, self.provenance, self.residual,
                           self.source)


def _err(field, value, allowed, source):
    return SpecimenError(field, value, allowed, f"macro-element calibration {source}")


def params_from_tables(t: dict, material: str | None = None, source: str = "") -> MacroParams:
    """Validate a calibration's TOML tables: format, material, every parameter present,
    finite and in range (names the field, the value and what is allowed)."""
    fmt = t.get("format")
    if isinstance(fmt, bool) or not isinstance(fmt, int):
        raise _err("format", fmt, f"the integer {FORMAT}", source)
    if fmt > FORMAT:
        raise _err("format", fmt, f"<= {FORMAT} (the file is newer than this vivo-bench)", source)
    if fmt < 1:
        raise _err("format", fmt, f"an integer in [1, {FORMAT}]", source)
    mat = t.get("material")
    if not isinstance(mat, str):
        raise _err("material", mat, "a foam family name (e.g. CF-Issa)", source)
    if material is not None and mat != material:
        raise _err("material", mat, f"{material} (the foam family asked for)", source)
    side = t.get("weak_side", "negative_x")
    if side not in WEAK_SIDES:
        raise _err("weak_side", side, " | ".join(WEAK_SIDES), source)
    p = t.get("parameters")
    if not isinstance(p, dict):
        raise _err("parameters", p, "a [parameters] table", source)
    unknown = sorted(set(p) - set(BOUNDS))
    if unknown:
        raise _err(f"parameters.{unknown[0]}", p[unknown[0]], " | ".join(BOUNDS), source)
    values = {}
    for key, (lo, hi) in BOUNDS.items():
        if key not in p:
            raise _err(f"parameters.{key}", "missing", f"a finite number in [{lo:g}, {hi:g}]",
                       source)
        v = p[key]
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        if not ok or not lo <= v <= hi:
            raise _err(f"parameters.{key}", v, f"a finite number in [{lo:g}, {hi:g}]", source)
        values[key] = float(v)
    return MacroParams(mat, values, WEAK_SIDES[side], dict(t.get("provenance", {})),
                       dict(t.get("residual", {})), source)


#: Validated shipped calibrations (frozen), by material and file modification time and
#: size: each run loads its set, and parsing the TOML was a few percent of a fast run.
_SHIPPED_PARAMS: dict = {}


def shipped_path(material: str):
    return resources.files("solver").joinpath(f"macro_{material}.toml")


def load_params(material: str = "CF-Issa", path: str | Path | None = None) -> MacroParams:
    """The shipped calibration of `material` (solver/macro_<material>.toml) or a user's
    file (from `vivo-bench calibrate --from-sph`), validated."""
    if path is None:
        src = shipped_path(material)
        if not src.is_file():
            raise SpecimenError("material", material, "a family with a shipped calibration: "
                                + " | ".join(shipped_materials()), "macro-element")
        st = src.stat()         # installed packages are directories (pip unpacks wheels)
        key = (material, st.st_mtime_ns, st.st_size)
        if key not in _SHIPPED_PARAMS:
            _SHIPPED_PARAMS[key] = params_from_tables(tomllib.loads(src.read_text()), material,
                                                      str(src.name))
        return _SHIPPED_PARAMS[key]
    return params_from_tables(read_toml(path, "calibration file", SpecimenError), material,
                              str(path))


def shipped_materials() -> list[str]:
    names = [p.name for p in resources.files("solver").iterdir()]
    return sorted(n[len("macro_"):-len(".toml")] for n in names
                  if n.startswith("macro_") and n.endswith(".toml"))


def initial_state() -> np.ndarray:
    return np.zeros(L.NSTATE)


class MacroFoam:
    """The macro-element as a foam model of the seam (solver/codes.py); its fixture
    coupling (FC weld, BSJ joint) is added by `solver.specimen.Specimen`."""

    name = "macro"

    def __init__(self, params: MacroParams):
        from solver.codes import FOAM_MACRO
        self.kind = FOAM_MACRO
        self.params = params
        self._par = params.packed()

    def parameters(self) -> np.ndarray:
        return self._par

    def initial_state(self) -> np.ndarray:
        return initial_state()

    def fields_of(self, block: np.ndarray) -> dict:
        return {"patch_plastic_settlement_m": block[L.S_KAPPA:L.S_KAPPA + L.NPATCH].copy(),
                "lateral_slip_m": block[L.S_SLIP:L.S_SLIP + 2].copy(),
                "dissipated_j": float(block[L.S_DISS])}

    @property
    def weak_side(self) -> int:
        return int(self.params.weak_side)

    def describe(self) -> dict:
        p = self.params
        d = {"name": self.name, "material_family": p.material, "calibration": p.source,
             "calibration_resolution_per_edge": p.provenance.get("resolution_per_edge"),
             "calibration_date": p.provenance.get("date")}
        d.update(p.values)
        return d


def build_foam(family: str = "CF-Issa", calibration: str | Path | None = None) -> MacroFoam:
    """The macro-element of a foam family from its shipped calibration (or a user's
    file made by `vivo-bench calibrate --from-sph`)."""
    return MacroFoam(load_params(family, calibration))
