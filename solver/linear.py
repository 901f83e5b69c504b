"""`linear` foam: a constant 6x6 stiffness at the cage's bottom-face centre (controller analysis).

wrench = -K (pose - pose0); K symmetric positive semi-definite, SI (N/m, N/rad,
N.m/m, N.m/rad) in the axis order of solver/codes.py. The default K is the elastic
tangent of the default Winkler specimen under the FC weld (solver/factory.py), so a
controller tuned on one behaves the same on the other at small load.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from solver.codes import FOAM_LINEAR, L_K, L_POSE0, STATUS_OK
from solver.errors import SpecimenError


@njit(cache=True, _nrt=False)
def foam_linear(par, po, state, so, cp, commit, w):
    """w = -K (cp - pose0) with K at par[po + L_K] (row-major), pose0 at par[po + L_POSE0]."""
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc -= par[po + L_K + 6 * i + j] * (cp[j] - par[po + L_POSE0 + j])
        w[i] = acc
    return STATUS_OK


class LinearFoam:
    """A stiffness at the attachment point; no state."""

    name = "linear"
    kind = FOAM_LINEAR
    weak_side = -1        # no split: the default layout's weak side (x < 0)

    def __init__(self, stiffness: np.ndarray, pose0: np.ndarray | None = None):
        K = np.asarray(stiffness, dtype=float)
        if K.shape != (6, 6) or not np.isfinite(K).all():
            raise SpecimenError("stiffness", K.shape, "a finite 6x6 matrix")
        if not np.allclose(K, K.T, rtol=1e-9, atol=1e-9 * np.abs(K).max()):
            raise SpecimenError("stiffness", "asymmetric", "a symmetric matrix")
        if np.linalg.eigvalsh(K).min() < -1e-9 * np.abs(K).max():
            raise SpecimenError("stiffness", "indefinite", "a positive semi-definite matrix")
        self.stiffness = K
        self.pose0 = np.zeros(6) if pose0 is None else np.asarray(pose0, dtype=float)

    def parameters(self) -> np.ndarray:
        return np.concatenate([self.stiffness.ravel(), self.pose0])

    def initial_state(self) -> np.ndarray:
        return np.zeros(0)

    def fields_of(self, block: np.ndarray) -> dict:
        return {}

    def describe(self) -> dict:
        return {"name": self.name, "stiffness_diag": np.diag(self.stiffness).tolist()}
