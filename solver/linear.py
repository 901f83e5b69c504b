"""`linear` specimen: a constant 6x6 stiffness at the attachment point (controller analysis).

wrench = -K (pose - pose0); K symmetric positive semi-definite, SI (N/m, N/rad,
N.m/m, N.m/rad) in the axis order of solver/specimen.py. The default K is the
elastic tangent of the default Winkler specimen under the FC weld, so a controller
tuned on one behaves the same on the other at small load.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from solver.specimen import KIND_LINEAR, STATUS_OK, CompiledSpecimen, SpecimenError


@njit(cache=True)
def respond_linear(fpar, state, pose, wrench):
    """fpar[0:36] = K row-major, fpar[36:42] = pose0; commits the pose into state[0:6]."""
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc -= fpar[6 * i + j] * (pose[j] - fpar[36 + j])
        wrench[i] = acc
        state[i] = pose[i]
    return STATUS_OK


class LinearSpecimen(CompiledSpecimen):
    name = "linear"

    def __init__(self, stiffness: np.ndarray, pose0: np.ndarray | None = None):
        K = np.asarray(stiffness, dtype=float)
        if K.shape != (6, 6) or not np.isfinite(K).all():
            raise SpecimenError("stiffness", K.shape, "a finite 6x6 matrix")
        if not np.allclose(K, K.T, rtol=1e-9, atol=1e-9 * np.abs(K).max()):
            raise SpecimenError("stiffness", "asymmetric", "a symmetric matrix")
        if np.linalg.eigvalsh(K).min() < -1e-9 * np.abs(K).max():
            raise SpecimenError("stiffness", "indefinite", "a positive semi-definite matrix")
        p0 = np.zeros(6) if pose0 is None else np.asarray(pose0, dtype=float)
        super().__init__(KIND_LINEAR, np.concatenate([K.ravel(), p0]), np.zeros((1, 4)),
                         np.zeros((1, 2)), np.zeros(6))
        self.stiffness = K

    def cage_pose_of(self, arrays):
        return arrays[:6].copy()

    def describe(self) -> dict:
        return {"name": self.name, "stiffness_diag": np.diag(self.stiffness).tolist()}
