"""Quasi-static force-controlled driver of the macro-element (calibration and tests).

Reproduces the SPH probes' loading (solver/calibration_probes.py): a vertical force P
(N, compressive) pushes the cage down at its bottom-face centre, the `locked` degrees
of freedom (x, y, z, rx, ry, rz; world) are held at zero, every free one carries no
load. Per force sample the cage pose is solved by Newton (finite-difference
Jacobian on the free DOFs, backtracking), in `substeps` equal force increments.
The rig never uses this: it drives the element tick by tick through its kernel.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from solver.macro_element import initial_state, macro_wrench

#: Equilibrium tolerance: forces 1e-7 of max(P, 1 N), moments over a 10 mm arm.
_TOL = 1e-7
_ARM_M = 0.01
_MAXIT = 40
_H = 1e-9


@njit(cache=True)
def _residual(mpar, state, pose, load, free, out, w):
    status = macro_wrench(mpar, state, pose, False, w)
    for i in range(6):
        out[i] = (w[i] - load[i]) / (1.0 if i < 3 else _ARM_M) if free[i] else 0.0
    return status


@njit(cache=True)
def drive_force(mpar, state, forces, free, substeps, poses, wrenches):
    """For each force (N) solve the pose; commits each converged step. Returns the
    number of samples done (< len(forces) when a step did not converge)."""
    pose = state[0:6].copy()
    load = np.zeros(6)
    r = np.zeros(6)
    r2 = np.zeros(6)
    w = np.zeros(6)
    trial = np.zeros(6)
    nf = 0
    for i in range(6):
        if free[i]:
            nf += 1
    idx = np.zeros(nf, dtype=np.int64)
    c = 0
    for i in range(6):
        if free[i]:
            idx[c] = i
            c += 1
    prev = 0.0
    kscale = 0.25 * (mpar[0] + mpar[5])
    for s in range(forces.shape[0]):
        for sub in range(1, substeps + 1):
            p = prev + (forces[s] - prev) * sub / substeps
            load[2] = p
            if free[2] and p > 0.0 and pose[2] > -1e-12:
                pose[2] = -p / kscale
            ok = False
            for _ in range(_MAXIT):
                _residual(mpar, state, pose, load, free, r, w)
                nr = 0.0
                for i in range(6):
                    nr = max(nr, abs(r[i]))
                if nr < _TOL * max(abs(p), 1.0):
                    ok = True
                    break
                J = np.zeros((nf, nf))
                for a in range(nf):
                    trial[:] = pose
                    trial[idx[a]] += _H
                    _residual(mpar, state, trial, load, free, r2, w)
                    for b in range(nf):
                        J[b, a] = (r2[idx[b]] - r[idx[b]]) / _H
                rhs = np.zeros(nf)
                jmax = 0.0
                for b in range(nf):
                    rhs[b] = -r[idx[b]]
                    jmax = max(jmax, abs(J[b, b]))
                # a ridge keeps a DOF with no stiffness (out of contact) where it is
                for b in range(nf):
                    J[b, b] += 1e-12 * max(jmax, 1.0) * (1.0 if J[b, b] >= 0.0 else -1.0)
                dx = np.linalg.solve(J, rhs)
                lam = 1.0
                for _ls in range(20):
                    trial[:] = pose
                    for a in range(nf):
                        trial[idx[a]] += lam * dx[a]
                    _residual(mpar, state, trial, load, free, r2, w)
                    n2 = 0.0
                    for i in range(6):
                        n2 = max(n2, abs(r2[i]))
                    if n2 < nr or lam < 1e-4:
                        break
                    lam *= 0.5
                pose[:] = trial
            if not ok:
                return s
            macro_wrench(mpar, state, pose, True, w)
        prev = forces[s]
        poses[s] = pose
        wrenches[s] = w
    return forces.shape[0]


@dataclass
class PushResult:
    """Poses (n, 6: m, rad) and foam wrenches on the cage (n, 6: N, N.m) per force (N)."""

    force_n: np.ndarray
    pose: np.ndarray
    wrench: np.ndarray
    state: np.ndarray
    done: int

    @property
    def subsidence_m(self) -> np.ndarray:
        return -self.pose[:, 2]

    @property
    def tilt_rad(self) -> np.ndarray:
        """Magnitude of the tilt (rad, from the rx and ry rotation-vector components)."""
        return np.hypot(self.pose[:, 3], self.pose[:, 4])


def push(mpar: np.ndarray, forces, locked=(True, True, False, True, True, True),
         state: np.ndarray | None = None, substeps: int = 4) -> PushResult:
    """Drive the element through vertical forces (N) with the `locked` DOFs held."""
    f = np.ascontiguousarray(forces, dtype=np.float64)
    st = initial_state() if state is None else state
    free = np.array([not bool(k) for k in locked])
    poses = np.full((f.size, 6), math.nan)
    wr = np.full((f.size, 6), math.nan)
    done = drive_force(np.ascontiguousarray(mpar, dtype=np.float64), st, f, free, int(substeps),
                       poses, wr)
    return PushResult(f, poses, wr, st, int(done))
