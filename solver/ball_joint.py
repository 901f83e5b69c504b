"""BSJ coupling: cage tilt relative to the pushrod solved against joint friction (numba).

Works on any foam model (it calls the foam only through solver/foams.py). Parameters
and state: the P_J_* and S_J_* entries of solver/codes.py.

Geometry (small rotations, second order kept for the lift of the swinging cage): the
joint centre c is the rig's attachment point, a height L above the cage's bottom-face
centre (L = P_J_HEIGHT: the socket on the cage top by default, or the long-pushrod
pivot); the cage bottom centre b = c + (-L th_y, L th_x, -L + L (th_x^2 + th_y^2) / 2)
with th = rig rotation + phi, phi the cage's tilt relative to the pushrod (x, y).
Cage moment balance about c:

    r(phi) = g(phi) + tau_joint(phi) = 0,   g = M_foam(b) + (b - c) x F_foam  (x, y)

The rig then carries F_foam at c and the moment -tau_joint (plus the IE moment).

The solve, per tick, is Newton on phi with the Jacobian split in two:
- the joint's part d tau / d phi in closed form (stick: -k I; slip: the projection
  -(cap k / |t|) (I - n n^T) across the torque direction n), so the friction law's
  kinks are handled exactly;
- the foam's part d g / d phi, which changes slowly along a load path, carried from
  tick to tick in the state (S_J_JAC), secant-updated (Broyden) from the iterates and
  refreshed by finite differences only when the carried one fails to converge within
  a few steps (or before the first contact).
The iteration starts from the last tilt plus its last change (S_J_STEP). Along a
smooth path a tick then costs one or two foam evaluations (each trial is evaluated
with commit on a copy of the state it is put back from, so the converged one is
already committed), where a finite-difference Jacobian every iteration cost three
per iteration and a commit.

Converged when |r| <= max(_TOL_NM, _TOL_REL |F| L): the foams' own consistency
solves close the load to about 1e-6 of its size (solver/macro_element.py,
solver/winkler.py), which sets the moment precision any tilt can reach; at 4 kN and
L = 10 mm that is 4e-5 N.m (1e-9 rad of tilt in stick). No root within _MAXIT
iterations and a residual above max(_FAIL_NM, _FAIL_REL |F| L) is a failure: the
kernel returns STATUS_FAILED, commits nothing, and leaves the residual and its limit
in S_J_FAIL for the diagnosis (`joint_diagnosis`).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from solver.codes import (P_FOAM_STATE, P_J_HEIGHT, P_J_MU, P_J_RADIUS, P_J_STICK, P_SCRATCH,
                          S_CAGE, SC_COPY, SC_CP, SC_WF,
                          S_J_FAIL, S_J_JAC, S_J_JOK, S_J_PHI, S_J_SLIP, S_J_STEP,
                          FOAM_PROXY, STATUS_FAILED, STATUS_OK, STATUS_RESOLVE, X_TRUST_R)
from solver.foams import foam_wrench

_TOL_REL = 1e-6      # converged when |residual| <= max(_TOL_NM, _TOL_REL |F| L) N.m
_TOL_NM = 1e-6
_FAIL_NM = 1e-3      # failed when |residual| > max(_FAIL_NM, _FAIL_REL |F| L) N.m
_FAIL_REL = 1e-6
_MAXIT = 30
_REFRESH_AFTER = 3   # Newton steps on the carried foam Jacobian before it is re-measured
_FD_STEP = 1e-8      # finite-difference tilt step (rad) for the foam Jacobian
_MAX_STEP = 1e-3     # a Newton step is limited to 1 mrad: the friction law is piecewise
_STILL = 1e-13       # a Newton step below this (rad) moves nothing the foam can resolve


@njit(cache=True, inline="always")
def _cage_pose(pose, phi0, phi1, L, cp):
    thx = pose[3] + phi0
    thy = pose[4] + phi1
    cp[0] = pose[0] - L * thy
    cp[1] = pose[1] + L * thx
    cp[2] = pose[2] + 0.5 * L * (thx * thx + thy * thy)
    cp[3] = thx
    cp[4] = thy
    cp[5] = pose[5]


@njit(cache=True, inline="always")
def _joint_torque(fpar, state, phi0, phi1, fmag):
    """Regularised Coulomb torque on the cage (N.m) and its closed-form Jacobian:
    (tx, ty, j00, j01, j10, j11, slipped x, slipped y). Inlined: where a caller drops
    the slip or the Jacobian, their divisions go too."""
    cap = fpar[P_J_MU] * fmag * fpar[P_J_RADIUS]
    k = cap / fpar[P_J_STICK]
    tx = -k * (phi0 - state[S_J_SLIP])
    ty = -k * (phi1 - state[S_J_SLIP + 1])
    mag = math.sqrt(tx * tx + ty * ty)
    j00, j01, j10, j11 = -k, 0.0, 0.0, -k
    if mag > cap and mag > 0.0:
        f = cap / mag
        nx, ny = tx / mag, ty / mag
        tx *= f
        ty *= f
        # d(cap t / |t|)/d phi = -(cap k / |t|) (I - n n^T)
        j00 = -k * f * (1.0 - nx * nx)
        j01 = k * f * nx * ny
        j10 = j01
        j11 = -k * f * (1.0 - ny * ny)
    if k > 0.0:
        return tx, ty, j00, j01, j10, j11, phi0 + tx / k, phi1 + ty / k
    return tx, ty, j00, j01, j10, j11, phi0, phi1


@njit(cache=True, _nrt=False, error_model="numpy")
def _foam_moment(kind, fpar, state, pose, phi0, phi1, commit, wf, cp):
    """Foam wrench for tilt phi; returns (status, g_x, g_y, |F|, r_z): the moment of
    the foam's wrench about the joint centre (N.m), without the joint's torque.
    Commits the foam and the cage pose when `commit`."""
    L = fpar[P_J_HEIGHT]
    _cage_pose(pose, phi0, phi1, L, cp)
    status = foam_wrench(kind, fpar, state, cp, commit, wf)
    if commit:
        for k in range(6):
            state[S_CAGE + k] = cp[k]
    fmag = math.sqrt(wf[0] ** 2 + wf[1] ** 2 + wf[2] ** 2)
    bx = cp[0] - pose[0]
    by = cp[1] - pose[1]
    bz = cp[2] - pose[2] - L
    # M_foam + (b - c) x F
    gx = wf[3] + by * wf[2] - bz * wf[1]
    gy = wf[4] + bz * wf[0] - bx * wf[2]
    gz = wf[5] + bx * wf[1] - by * wf[0]
    return status, gx, gy, fmag, gz


@njit(cache=True, _nrt=False, error_model="numpy")
def _measure_jacobian(kind, fpar, state, pose, phi0, phi1, gx, gy, wf, cp):
    """Forward-difference d g / d phi at phi (no commit) into state[S_J_JAC]."""
    h = _FD_STEP
    _, ax, ay, _, _ = _foam_moment(kind, fpar, state, pose, phi0 + h, phi1, False, wf, cp)
    _, bx, by, _, _ = _foam_moment(kind, fpar, state, pose, phi0, phi1 + h, False, wf, cp)
    state[S_J_JAC] = (ax - gx) / h
    state[S_J_JAC + 1] = (bx - gx) / h
    state[S_J_JAC + 2] = (ay - gy) / h
    state[S_J_JAC + 3] = (by - gy) / h
    state[S_J_JOK] = 1.0


@njit(cache=True, inline="always")
def _put_back(state, lo, hi, copy):
    """state[lo:hi] from its copy at state[copy:] (no slices: no views, no temporaries)."""
    for k in range(lo, hi):
        state[k] = state[copy + k]


@njit(cache=True, _nrt=False, error_model="numpy")
def respond_bsj(kind, fpar, state, pose, wrench):
    """Rig wrench at the ball centre for rig pose `pose`; commits the equilibrium
    (nothing when it fails: STATUS_FAILED, residual in state[S_J_FAIL]).

    Every trial is evaluated with commit, on a copy of the foam's state block taken
    first and put back before the next trial: the trial that converges is then
    already committed (one foam evaluation on a tick the predictor gets right).
    Trials and the copy use the scratch after the live state (solver/codes.py SC_*):
    the kernel allocates nothing."""
    so = int(fpar[P_FOAM_STATE])
    sc = int(fpar[P_SCRATCH])           # the live state ends here, the scratch starts
    wf = state[sc + SC_WF:sc + SC_WF + 6]
    cp = state[sc + SC_CP:sc + SC_CP + 6]
    bak = sc + SC_COPY                  # the live state's copy: state[bak + k] = state[k]
    # only what a trial's commit writes and _put_back restores: the cage pose and the
    # foam block (the header's joint entries between them are this solve's own)
    for k in range(S_CAGE, S_CAGE + 6):
        state[bak + k] = state[k]
    for k in range(so, sc):
        state[bak + k] = state[k]
    L = fpar[P_J_HEIGHT]
    last0 = state[S_J_PHI]
    last1 = state[S_J_PHI + 1]
    p0 = last0 + state[S_J_STEP]
    p1 = last1 + state[S_J_STEP + 1]
    ok = False
    committed = False
    best0, best1, best_r = p0, p1, math.inf
    br0, br1 = 0.0, 0.0      # the residual moment at the best iterate (N.m)
    prev0, prev1, pgx, pgy = 0.0, 0.0, 0.0, 0.0
    since = 0            # Newton steps on the carried foam Jacobian this tick
    fmag = 0.0
    status = STATUS_OK
    gz = 0.0
    aim0, aim1 = 0.0, 0.0    # Newton correction left at the accepted trial (rad)
    converged = False
    tx, ty, sx, sy = 0.0, 0.0, 0.0, 0.0
    for it in range(_MAXIT):
        status, gx, gy, fmag, gz = _foam_moment(kind, fpar, state, pose, p0, p1, True, wf, cp)
        if status == STATUS_FAILED:
            _put_back(state, so, sc, bak)
            _put_back(state, S_CAGE, S_CAGE + 6, bak)
            return STATUS_FAILED          # the foam's own failure (its diagnosis)
        if wf[2] <= 0.0:
            # out of contact nothing acts on the cage: its tilt stays where it was
            state[S_J_JOK] = 0.0
            ok = True
            committed = p0 == last0 and p1 == last1
            p0, p1 = last0, last1
            break
        tx, ty, j00, j01, j10, j11, sx, sy = _joint_torque(fpar, state, p0, p1, fmag)
        r0 = gx + tx
        r1 = gy + ty
        res = max(abs(r0), abs(r1))
        if res < best_r:
            best0, best1, best_r = p0, p1, res
            br0, br1 = r0, r1
        if res <= max(_TOL_NM, _TOL_REL * fmag * L):
            ok = True
            committed = True
            converged = True        # tx, ty, sx, sy are this trial's: the tick's torque
            if state[S_J_JOK] > 0.5:
                # the predictor aims at the root, not at this tick's tolerance-wide
                # miss: a miss extrapolated tick after tick would drift the tilt
                a00 = state[S_J_JAC] + j00
                a01 = state[S_J_JAC + 1] + j01
                a10 = state[S_J_JAC + 2] + j10
                a11 = state[S_J_JAC + 3] + j11
                det = a00 * a11 - a01 * a10
                if det != 0.0 and math.isfinite(det):
                    aim0 = (a11 * r0 - a01 * r1) / det
                    aim1 = (-a10 * r0 + a00 * r1) / det
            break
        _put_back(state, so, sc, bak)        # not this trial: the foam as it was
        if it > 0:
            # Broyden: the carried foam Jacobian through the last secant
            s0 = p0 - prev0
            s1 = p1 - prev1
            ss = s0 * s0 + s1 * s1
            if ss > 0.0:
                e0 = gx - pgx - (state[S_J_JAC] * s0 + state[S_J_JAC + 1] * s1)
                e1 = gy - pgy - (state[S_J_JAC + 2] * s0 + state[S_J_JAC + 3] * s1)
                state[S_J_JAC] += e0 * s0 / ss
                state[S_J_JAC + 1] += e0 * s1 / ss
                state[S_J_JAC + 2] += e1 * s0 / ss
                state[S_J_JAC + 3] += e1 * s1 / ss
        if state[S_J_JOK] < 0.5 or since == _REFRESH_AFTER:
            _measure_jacobian(kind, fpar, state, pose, p0, p1, gx, gy, wf, cp)
            since = 0
        a00 = state[S_J_JAC] + j00
        a01 = state[S_J_JAC + 1] + j01
        a10 = state[S_J_JAC + 2] + j10
        a11 = state[S_J_JAC + 3] + j11
        det = a00 * a11 - a01 * a10
        if det == 0.0 or not math.isfinite(det):
            if since == 0:
                break
            state[S_J_JOK] = 0.0          # a degenerate carried estimate: re-measure
            continue
        d0 = (a11 * r0 - a01 * r1) / det
        d1 = (-a10 * r0 + a00 * r1) / det
        step = max(abs(d0), abs(d1))
        if step < _STILL:
            # the iterate no longer moves: the residual is the foam's own precision
            ok = res <= max(_FAIL_NM, _FAIL_REL * fmag * L)
            break
        if step > _MAX_STEP:
            d0 *= _MAX_STEP / step
            d1 *= _MAX_STEP / step
        prev0, prev1, pgx, pgy = p0, p1, gx, gy
        p0 -= d0
        p1 -= d1
        since += 1
    resolve = False
    if not ok:
        # Newton wandered on the kinks of the friction laws: keep the best iterate
        p0, p1 = best0, best1
        limit = max(_FAIL_NM, _FAIL_REL * fmag * L)
        snap = False
        if best_r > limit and kind == FOAM_PROXY:
            # A host-solved foam (the SPH's tangent proxy) whose moment exceeds the
            # joint's friction torque with a tangent that pushes on: the joint slips and
            # the cage snaps, with no static tilt near this one (Newton's steps then
            # head for the slip branch's false root, behind the stick region). Commit
            # the tilt one trust radius on, in the direction of the unbalanced moment,
            # and ask the host to re-solve the foam there (STATUS_RESOLVE): the snap is
            # followed in trust-region steps, each re-equilibrated by the host, until
            # the foam catches the cage.
            tx, ty, _, _, _, _, _, _ = _joint_torque(fpar, state, best0, best1, fmag)
            cap = fpar[P_J_MU] * fmag * fpar[P_J_RADIUS]
            rn = math.sqrt(br0 * br0 + br1 * br1)
            if rn > 0.0 and math.sqrt(tx * tx + ty * ty) >= (1.0 - 1e-6) * cap:
                step = state[so + X_TRUST_R]
                p0 = best0 + step * br0 / rn
                p1 = best1 + step * br1 / rn
                snap = True
        if snap:
            resolve = True
            committed = False
            aim0, aim1 = 0.0, 0.0
            state[S_J_JOK] = 0.0
        elif best_r > limit:
            state[S_J_FAIL] = best_r
            state[S_J_FAIL + 1] = limit
            state[S_J_JOK] = 0.0
            _put_back(state, S_CAGE, S_CAGE + 6, bak)
            return STATUS_FAILED
    if not committed:
        _put_back(state, so, sc, bak)
        status, gx, gy, fmag, gz = _foam_moment(kind, fpar, state, pose, p0, p1, True, wf, cp)
    if not converged:
        tx, ty, _, _, _, _, sx, sy = _joint_torque(fpar, state, p0, p1, fmag)
    state[S_J_SLIP] = sx
    state[S_J_SLIP + 1] = sy
    state[S_J_STEP] = p0 - aim0 - last0
    state[S_J_STEP + 1] = p1 - aim1 - last1
    state[S_J_PHI] = p0
    state[S_J_PHI + 1] = p1
    wrench[0] = wf[0]
    wrench[1] = wf[1]
    wrench[2] = wf[2]
    wrench[3] = -tx
    wrench[4] = -ty
    wrench[5] = gz
    if resolve and status != STATUS_FAILED:
        return STATUS_RESOLVE
    return status


def joint_diagnosis(state: np.ndarray) -> str:
    """Why the joint solve failed ('' if it never did), from state[S_J_FAIL]."""
    res, limit = float(state[S_J_FAIL]), float(state[S_J_FAIL + 1])
    if res <= 0.0:
        return ""
    return (f"BSJ joint: no cage tilt balances the moment about the ball centre within "
            f"{_MAXIT} Newton steps (residual {res:.3g} N.m > {limit:.3g} N.m)")
