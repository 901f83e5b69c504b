"""Tangent-proxy foam: a host-solved model (SPH) seen by the tick loop through its tangent.

State block (solver/codes.py, X_*), written by the host at every re-solve: the solved
cage pose P0, the foam's wrench on the cage there W0, the tangent K = -dW/dpose and
the trust radii. Each call extrapolates

    w = W0 - K (cage pose - P0)

and returns STATUS_RESOLVE once |translation - P0| > X_TRUST_T or |rotation - P0| >
X_TRUST_R (Euclidean norms of the translation and of the small-rotation vector); the
host then re-equilibrates the real model at the committed cage pose (X_LAST) and
writes the new P0, W0, K (solver/sph/specimen.py).
"""
from __future__ import annotations

import math

from numba import njit

from solver.codes import (STATUS_OK, STATUS_RESOLVE, X_K, X_LAST, X_P0, X_TRUST_R, X_TRUST_T,
                          X_W0)


@njit(cache=True)
def foam_proxy(par, po, state, so, cp, commit, w):
    dt = 0.0
    dr = 0.0
    for i in range(6):
        acc = state[so + X_W0 + i]
        for j in range(6):
            acc -= state[so + X_K + 6 * i + j] * (cp[j] - state[so + X_P0 + j])
        w[i] = acc
        d = cp[i] - state[so + X_P0 + i]
        if i < 3:
            dt += d * d
        else:
            dr += d * d
    if commit:
        for i in range(6):
            state[so + X_LAST + i] = cp[i]
    if math.sqrt(dt) > state[so + X_TRUST_T] or math.sqrt(dr) > state[so + X_TRUST_R]:
        return STATUS_RESOLVE
    return STATUS_OK
