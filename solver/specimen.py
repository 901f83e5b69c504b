"""The Specimen interface (DESIGN.md): a foam model in a fixture coupling, one compiled kernel.

How to plug a new specimen in: solver/codes.py (its docstring is the guide). In short,
`Specimen(foam, fixture)` packs the fixture coupling's parameters (FC weld or BSJ
joint, solver/fixtures.py) and the foam model's own blocks into one parameter vector
`par` and one state vector, and every call - the Python methods here and the rig's
compiled tick loop - goes through `solver.dispatch.respond(kind, par, state, pose,
wrench) -> status`.

Axis order of every pose and wrench 6-array: x (AP), y (ML), z (SI), rx (AA), ry (FE),
rz (IE); SI units: m and rad for poses, N and N.m for wrenches.

- `pose`: the rig-side attachment point of the fixture relative to its reference
  position (where the cage rests on the foam at zero load). Rotations are small-angle
  components about the rig axes, taken about the attachment point.
- `wrench`: what the specimen (with its fixture) exerts on the rig at the attachment
  point, in rig axes; compression pushes the rig up, so compressive VL is +Fz.

The rig uses only: `kernel()` (the handle its tick loop passes on), `reset`,
`respond`, `tangent`, `state`, `resolve` (after the kernel returned STATUS_RESOLVE),
`weak_side` and `describe`. The committed cage pose (bottom-face centre, relative to
its zero-load position on the foam surface) is state[S_CAGE:S_CAGE + 6].
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np

from solver.codes import (FOAM_NAMES, NP_HEAD, NS_HEAD, P_FIXTURE, P_FOAM_PAR, P_FOAM_STATE,
                          P_J_HEIGHT, P_J_MU, P_J_RADIUS, P_J_STICK, P_SCRATCH, S_CAGE, S_J_PHI,
                          SC_COPY, FIXTURE_JOINT,
                          STATUS_FAILED, STATUS_RESOLVE)
from solver.dispatch import respond as _respond
from solver.errors import SpecimenError
from solver.fixtures import FixtureCoupling

__all__ = ["Specimen", "SpecimenError", "SpecimenState", "FoamModel", "KernelHandle"]

#: Axis order of the 6-arrays (same as rig/axes.py).
AXIS_ORDER = ("x", "y", "z", "rx", "ry", "rz")


@dataclass
class SpecimenState:
    """Committed state for output: cage pose (relative to the foam surface) and fields."""

    cage_pose: np.ndarray                  # (6,) m, rad; cage bottom-face centre
    wrench: np.ndarray                     # (6,) N, N.m on the rig at the attachment point
    fields: dict = field(default_factory=dict)   # named arrays (e.g. column plastic strain)


class KernelHandle(NamedTuple):
    """What the compiled tick loop needs: `respond(kind, par, state, pose, wrench)`."""

    kind: int
    par: np.ndarray
    state: np.ndarray


class FoamModel(Protocol):
    """A foam model of the seam (solver/codes.py): the compiled kernel is chosen by `kind`."""

    name: str
    kind: int
    weak_side: int

    def parameters(self) -> np.ndarray: ...
    def initial_state(self) -> np.ndarray: ...
    def fields_of(self, block: np.ndarray) -> dict: ...
    def describe(self) -> dict: ...


class Specimen:
    """A foam model held by a fixture coupling, as packed arrays for the compiled kernel."""

    def __init__(self, foam: FoamModel, fixture: FixtureCoupling | None = None):
        self.foam = foam
        self.fixture = fixture or FixtureCoupling()
        if foam.kind not in range(len(FOAM_NAMES)):
            raise SpecimenError("foam.kind", foam.kind, f"a code of solver/codes.py: {FOAM_NAMES}")
        head = np.zeros(NP_HEAD)
        head[P_FIXTURE] = self.fixture.code
        head[P_FOAM_PAR] = NP_HEAD
        head[P_FOAM_STATE] = NS_HEAD
        head[P_J_HEIGHT] = self.fixture.joint_height_m
        head[P_J_MU] = self.fixture.joint_friction
        head[P_J_RADIUS] = self.fixture.ball_radius_m
        head[P_J_STICK] = self.fixture.stick_angle_rad
        self.kind = int(foam.kind)
        live = np.concatenate([np.zeros(NS_HEAD), foam.initial_state()]).astype(np.float64)
        self._live = live.size
        head[P_SCRATCH] = live.size
        # the BSJ joint solve's scratch after the live state (solver/codes.py SC_*)
        scratch = SC_COPY + live.size if self.fixture.code == FIXTURE_JOINT else 0
        self.par = np.ascontiguousarray(np.concatenate([head, foam.parameters()]), dtype=np.float64)
        self._initial = np.concatenate([live, np.zeros(scratch)])
        self.arrays = np.array(self._initial)   # the live state vector (kernel-owned)
        self._pose = np.zeros(6)
        self._wrench = np.zeros(6)

    @property
    def name(self) -> str:
        return self.foam.name

    def kernel(self) -> KernelHandle:
        """The arrays the compiled tick loop passes to solver.dispatch.respond (live views)."""
        return KernelHandle(self.kind, self.par, self.arrays)

    def foam_block(self) -> np.ndarray:
        """The foam's own state block (a live view)."""
        return self.arrays[NS_HEAD:self._live]

    def reset(self) -> None:
        self.arrays[:] = self._initial
        self._pose[:] = 0.0
        self._wrench[:] = 0.0
        if hasattr(self.foam, "reset"):
            self.foam.reset(self.foam_block())

    def respond(self, pose) -> np.ndarray:
        """Wrench (N, N.m) on the rig for `pose` (m, rad); commits the step (and re-solves
        a host-solved foam that asked for it)."""
        p = np.ascontiguousarray(pose, dtype=np.float64)
        if p.shape != (6,) or not np.isfinite(p).all():
            raise SpecimenError("pose", pose, "six finite numbers (m, rad)")
        w = np.zeros(6)
        status = _respond(self.kind, self.par, self.arrays, p, w)
        if status == STATUS_RESOLVE:
            # a host-solved foam left its trust region: re-solve there, answer again
            self.resolve()
            status = _respond(self.kind, self.par, self.arrays, p, w)
        if status == STATUS_FAILED:
            why = f" ({self.diagnosis})" if self.diagnosis else ""
            raise SpecimenError("pose", p.tolist(), "a pose the specimen can equilibrate" + why)
        self._pose[:] = p
        self._wrench[:] = w
        return w.copy()

    def resolve(self) -> None:
        """Re-solve a host-solved foam at the committed cage pose (after STATUS_RESOLVE).
        Foams solved in the kernel every tick (linear, Winkler) never ask."""
        if hasattr(self.foam, "resolve"):
            self.foam.resolve(self.foam_block(), self.arrays[S_CAGE:S_CAGE + 6].copy())

    def tangent(self, step: float = 1e-7, pose=None, loading=None) -> np.ndarray:
        """6x6 stiffness -dW/dpose at the committed state (finite differences, no commit).

        `pose` (m, rad): where the state was committed; default the pose of the last
        `respond`. A rig's tick loop commits through the kernel, not `respond`, so the
        rig passes its own pose (RigCommands.specimen_tangent).
        `loading` (6, m or rad, only signs matter): the direction the pose is moving on
        a loading path; along each nonzero component the difference is one-sided in
        that direction, the loading branch a loop sees at a yielding state (central
        differences average it with the stiffer unloading branch there). Zero
        components and `loading` None: central differences.
        Step 1e-7 (m or rad) is small against any yield strain of the foam columns."""
        at = self._pose.copy() if pose is None else np.asarray(pose, dtype=np.float64).copy()
        signs = np.zeros(6) if loading is None else np.sign(np.asarray(loading, dtype=float))
        if at.shape != (6,) or signs.shape != (6,) or not np.isfinite(at).all():
            raise SpecimenError("pose/loading", (at.tolist(), signs.tolist()), "six finite numbers")

        def wrench(p):
            w = np.zeros(6)
            _respond(self.kind, self.par, self.arrays.copy(), p, w)
            return w

        w0 = wrench(at) if signs.any() else None
        K = np.zeros((6, 6))
        for j in range(6):
            plus = at.copy()
            if signs[j] != 0.0:
                plus[j] += signs[j] * step
                K[:, j] = -(wrench(plus) - w0) / (signs[j] * step)
            else:
                minus = at.copy()
                plus[j] += step
                minus[j] -= step
                K[:, j] = -(wrench(plus) - wrench(minus)) / (2.0 * step)
        return K

    def state(self) -> SpecimenState:
        fields = dict(self.foam.fields_of(self.foam_block()))
        fields["joint_tilt_rad"] = self.arrays[S_J_PHI:S_J_PHI + 2].copy()
        return SpecimenState(cage_pose=self.arrays[S_CAGE:S_CAGE + 6].copy(),
                             wrench=self._wrench.copy(), fields=fields)

    @property
    def weak_side(self) -> int:
        """Sign of x of the weaker foam (rotation towards it is reported positive)."""
        return self.foam.weak_side

    def run_info(self) -> dict:
        """Run figures of a host-solved foam (SPH: particles, sph_steps, resolves,
        max_ke_ratio); {} for foams solved in the kernel."""
        return dict(self.foam.run_info()) if hasattr(self.foam, "run_info") else {}

    def watch_resolves(self, callback):
        """Have `callback(model, record)` called after each re-solve of a host-solved
        foam (the SPH: solver/sph/specimen.py's SphFoam and ResolveRecord); returns that
        model (its run figures and field snapshots) or None for foams solved in the
        kernel, which never re-solve."""
        if not hasattr(self.foam, "resolve"):
            return None
        self.foam.on_resolve = callback
        return self.foam

    @property
    def diagnosis(self) -> str:
        """Why the specimen failed (STATUS_FAILED): its foam's account, else the BSJ
        joint solve's (solver/ball_joint.py)."""
        from solver.ball_joint import joint_diagnosis
        return getattr(self.foam, "diagnosis", "") or joint_diagnosis(self.arrays)

    def describe(self) -> dict:
        """Parameters for run metadata (plain JSON-able values)."""
        d = dict(self.foam.describe())
        d.update(self.fixture.describe())
        return d
