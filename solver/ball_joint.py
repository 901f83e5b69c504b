"""BSJ coupling: cage tilt relative to the pushrod solved against joint friction (numba).

Works on any foam model (it calls the foam only through solver/foams.py). Parameters
and state: the P_J_* and S_J_* entries of solver/codes.py.

Geometry (small rotations, second order kept for the lift of the swinging cage): the
joint centre c is the rig's attachment point, a height L above the cage's bottom-face
centre (L = P_J_HEIGHT: the socket on the cage top by default, or the long-pushrod
pivot); the cage bottom centre b = c + (-L th_y, L th_x, -L + L (th_x^2 + th_y^2) / 2)
with th = rig rotation + phi, phi the cage's tilt relative to the pushrod (x, y).
Cage moment balance about c:

    M_foam(b) + (b - c) x F_foam + tau_joint(phi) = 0      (x and y components)

solved for phi by Newton (finite-difference 2x2 Jacobian, no commit while iterating).
The rig then carries F_foam at c and the moment -tau_joint (plus the IE moment).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from solver.codes import (P_J_HEIGHT, P_J_MU, P_J_RADIUS, P_J_STICK, S_CAGE, S_J_PHI,
                          S_J_SLIP, STATUS_FAILED, STATUS_OK)
from solver.foams import foam_wrench

_TOL_REL = 1e-9      # converged when |residual| < _TOL_REL * max(1, |F| L) N.m
_FAIL_NM = 1e-3      # failed when |residual| > max(_FAIL_NM, _FAIL_REL |F| L) N.m
_FAIL_REL = 1e-6
_MAXIT = 30


@njit(cache=True)
def _cage_pose(pose, phi, L, cp):
    thx = pose[3] + phi[0]
    thy = pose[4] + phi[1]
    cp[0] = pose[0] - L * thy
    cp[1] = pose[1] + L * thx
    cp[2] = pose[2] + 0.5 * L * (thx * thx + thy * thy)
    cp[3] = thx
    cp[4] = thy
    cp[5] = pose[5]


@njit(cache=True)
def _joint_torque(fpar, state, phi, fmag, tau):
    """Regularised Coulomb torque on the cage (N.m); returns the slipped rotations."""
    cap = fpar[P_J_MU] * fmag * fpar[P_J_RADIUS]
    k = cap / fpar[P_J_STICK]
    tx = -k * (phi[0] - state[S_J_SLIP])
    ty = -k * (phi[1] - state[S_J_SLIP + 1])
    mag = math.sqrt(tx * tx + ty * ty)
    if mag > cap and mag > 0.0:
        tx *= cap / mag
        ty *= cap / mag
    tau[0] = tx
    tau[1] = ty
    if k > 0.0:
        return phi[0] + tx / k, phi[1] + ty / k
    return phi[0], phi[1]


@njit(cache=True)
def _residual(kind, fpar, state, pose, phi, commit, wf, cp, tau, r):
    """Moment residual about the joint centre (r, N.m); returns (foam status, slipped
    rotations); commits the foam and the cage pose when `commit`."""
    L = fpar[P_J_HEIGHT]
    _cage_pose(pose, phi, L, cp)
    status = foam_wrench(kind, fpar, state, cp, commit, wf)
    if commit:
        for k in range(6):
            state[S_CAGE + k] = cp[k]
    fmag = math.sqrt(wf[0] ** 2 + wf[1] ** 2 + wf[2] ** 2)
    sx, sy = _joint_torque(fpar, state, phi, fmag, tau)
    bx = cp[0] - pose[0]
    by = cp[1] - pose[1]
    bz = cp[2] - pose[2] - L
    # (b - c) x F
    r[0] = wf[3] + by * wf[2] - bz * wf[1] + tau[0]
    r[1] = wf[4] + bz * wf[0] - bx * wf[2] + tau[1]
    r[2] = wf[5] + bx * wf[1] - by * wf[0]
    return status, sx, sy


@njit(cache=True)
def respond_bsj(kind, fpar, state, pose, wrench):
    """Rig wrench at the ball centre for rig pose `pose`; commits the equilibrium."""
    phi = np.array([state[S_J_PHI], state[S_J_PHI + 1]])
    wf = np.zeros(6)
    cp = np.zeros(6)
    tau = np.zeros(2)
    r = np.zeros(3)
    r2 = np.zeros(3)
    h = 1e-8
    L = fpar[P_J_HEIGHT]
    ok = False
    best = np.array([phi[0], phi[1]])
    best_r = math.inf
    for _ in range(_MAXIT):
        _residual(kind, fpar, state, pose, phi, False, wf, cp, tau, r)
        scale = math.sqrt(wf[0] ** 2 + wf[1] ** 2 + wf[2] ** 2) * L
        if max(abs(r[0]), abs(r[1])) < best_r:
            best_r = max(abs(r[0]), abs(r[1]))
            best[0] = phi[0]
            best[1] = phi[1]
        if wf[2] <= 0.0 or (abs(r[0]) < _TOL_REL * max(1.0, scale)
                            and abs(r[1]) < _TOL_REL * max(1.0, scale)):
            # out of contact nothing acts on the cage: its tilt stays where it was
            ok = True
            break
        J = np.zeros((2, 2))
        for j in range(2):
            phi[j] += h
            _residual(kind, fpar, state, pose, phi, False, wf, cp, tau, r2)
            phi[j] -= h
            J[0, j] = (r2[0] - r[0]) / h
            J[1, j] = (r2[1] - r[1]) / h
        det = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
        if det == 0.0 or not math.isfinite(det):
            break
        d0 = (J[1, 1] * r[0] - J[0, 1] * r[1]) / det
        d1 = (-J[1, 0] * r[0] + J[0, 0] * r[1]) / det
        # limit a Newton step to 1 mrad: the friction law is only piecewise smooth
        step = max(abs(d0), abs(d1))
        if step > 1e-3:
            d0 *= 1e-3 / step
            d1 *= 1e-3 / step
        phi[0] -= d0
        phi[1] -= d1
    if not ok:
        # Newton wandered on the kinks of the friction laws: keep the best iterate
        phi[0] = best[0]
        phi[1] = best[1]
    status, sx, sy = _residual(kind, fpar, state, pose, phi, True, wf, cp, tau, r)
    state[S_J_SLIP] = sx
    state[S_J_SLIP + 1] = sy
    state[S_J_PHI] = phi[0]
    state[S_J_PHI + 1] = phi[1]
    wrench[0] = wf[0]
    wrench[1] = wf[1]
    wrench[2] = wf[2]
    wrench[3] = -tau[0]
    wrench[4] = -tau[1]
    wrench[5] = r[2]
    scale = math.sqrt(wf[0] ** 2 + wf[1] ** 2 + wf[2] ** 2) * L
    limit = max(_FAIL_NM, _FAIL_REL * scale)
    if not ok and (abs(r[0]) > limit or abs(r[1]) > limit):
        return STATUS_FAILED
    return status
