"""The Specimen interface (DESIGN.md) and the compiled-specimen wrapper shared by all models.

Axis order of every pose and wrench 6-array in solver/ is the rig's (rig/axes.py is
the one place that names them): index 0..5 = x (AP), y (ML), z (SI), rx (AA),
ry (FE), rz (IE). SI units: m and rad for poses, N and N.m for wrenches.

- `pose`: the rig-side attachment point of the fixture relative to its reference
  position (where the cage rests on the foam at zero load). Rotations are small-angle
  components about the rig axes, taken about the attachment point.
- `wrench`: what the specimen (with its fixture) exerts on the rig at the attachment
  point, in rig axes; compression pushes the rig up, so compressive VL is +Fz.

Each model is one numba kernel `respond(kind, fpar, cols, env, state, pose, wrench)
-> status` (solver/kernel.py) over its own arrays; the rig's compiled tick loop calls
it every tick and the Python methods below wrap the same kernel. Status codes:
STATUS_OK, STATUS_RESOLVE (the host should re-solve, e.g. an SPH specimen outside its
tangent's region), STATUS_FAILED (an inner solve did not converge; the rig aborts).
Every kernel keeps the committed cage pose (bottom-face centre, relative to its
zero-load position on the foam surface) in state[0:6], so the rig can record it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from solver.materials.errors import MaterialError

#: Axis order of the 6-arrays (same as rig/axes.py).
AXIS_ORDER = ("x", "y", "z", "rx", "ry", "rz")

#: Specimen kind codes the compiled kernel (solver/kernel.py) dispatches on.
KIND_LINEAR, KIND_WINKLER_FC, KIND_WINKLER_BSJ = 0, 1, 2

STATUS_OK = 0
STATUS_RESOLVE = 1
STATUS_FAILED = 2


class SpecimenError(MaterialError):
    """Bad specimen input (field, value, allowed), a ValueError like MaterialError."""


@dataclass
class SpecimenState:
    """Committed state for output: cage pose (relative to the foam surface) and fields."""

    cage_pose: np.ndarray                  # (6,) m, rad; cage bottom-face centre
    wrench: np.ndarray                     # (6,) N, N.m on the rig at the attachment point
    fields: dict = field(default_factory=dict)   # named arrays (e.g. column plastic strain)


class Specimen(Protocol):
    def reset(self) -> None: ...
    def respond(self, pose: np.ndarray) -> np.ndarray: ...
    def tangent(self) -> np.ndarray: ...
    def state(self) -> SpecimenState: ...


class CompiledSpecimen:
    """A specimen held as kernel arrays; Python methods call the compiled kernel.

    Subclasses fill `kind`, `fpar`, `cols`, `env` and `initial_state` and describe
    their state vector in `cage_pose_of` and `fields_of`."""

    name = "specimen"

    def __init__(self, kind: int, fpar: np.ndarray, cols: np.ndarray, env: np.ndarray,
                 initial_state: np.ndarray):
        self.kind = int(kind)
        self.fpar = np.ascontiguousarray(fpar, dtype=np.float64)
        self.cols = np.ascontiguousarray(cols, dtype=np.float64)
        self.env = np.ascontiguousarray(env, dtype=np.float64)
        self._initial = np.array(initial_state, dtype=np.float64)
        self.arrays = np.array(self._initial)   # the live state vector (kernel-owned)
        self._pose = np.zeros(6)
        self._wrench = np.zeros(6)

    def reset(self) -> None:
        self.arrays[:] = self._initial
        self._pose[:] = 0.0
        self._wrench[:] = 0.0

    def respond(self, pose) -> np.ndarray:
        """Wrench (N, N.m) on the rig for `pose` (m, rad); commits the step."""
        from solver.kernel import respond
        p = np.ascontiguousarray(pose, dtype=np.float64)
        if p.shape != (6,) or not np.isfinite(p).all():
            raise SpecimenError("pose", pose, "six finite numbers (m, rad)")
        w = np.zeros(6)
        status = respond(self.kind, self.fpar, self.cols, self.env, self.arrays, p, w)
        if status == STATUS_FAILED:
            raise SpecimenError("pose", p.tolist(), "a pose the specimen can equilibrate")
        self._pose[:] = p
        self._wrench[:] = w
        return w.copy()

    def resolve(self) -> None:
        """Re-equilibrate after the kernel returned STATUS_RESOLVE. The linear and
        Winkler kernels solve every tick and never ask, so there is nothing to do."""

    def tangent(self, step: float = 1e-7) -> np.ndarray:
        """6x6 stiffness -dW/dpose at the committed state (central differences, no commit).

        Step 1e-7 (m or rad) is small against any yield strain of the foam columns."""
        from solver.kernel import respond
        K = np.zeros((6, 6))
        for j in range(6):
            cols = []
            for sgn in (1.0, -1.0):
                st = self.arrays.copy()
                p = self._pose.copy()
                p[j] += sgn * step
                w = np.zeros(6)
                respond(self.kind, self.fpar, self.cols, self.env, st, p, w)
                cols.append(w)
            K[:, j] = -(cols[0] - cols[1]) / (2.0 * step)
        return K

    def cage_pose_of(self, arrays: np.ndarray) -> np.ndarray:
        return self._pose.copy()

    def fields_of(self, arrays: np.ndarray) -> dict:
        return {}

    def state(self) -> SpecimenState:
        return SpecimenState(cage_pose=self.cage_pose_of(self.arrays), wrench=self._wrench.copy(),
                             fields=self.fields_of(self.arrays))

    @property
    def weak_side(self) -> int:
        """Sign of x of the weaker foam (rotation towards it is reported positive); a
        model without a split keeps the default layout's -1."""
        return -1

    def describe(self) -> dict:
        """Parameters for run metadata (plain JSON-able values)."""
        return {"name": self.name}
