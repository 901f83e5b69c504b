"""The specimen seam: one leaf of codes, couplings around any foam, STATUS_RESOLVE honoured."""
import ast
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from solver import codes
from solver.codes import FOAM_PROXY, NX_STATE, X_K, X_P0, X_TRUST_R, X_TRUST_T, X_W0
from solver.factory import default_linear_stiffness, make, register
from solver.fixtures import FixtureCoupling
from solver.linear import LinearFoam
from solver.specimen import Specimen

ROOT = Path(__file__).resolve().parents[1]


def test_codes_and_rig_layout_are_leaves():
    """The two layout modules import nothing of the project (no circle can pass through)."""
    for rel in ("solver/codes.py", "rig/layout.py"):
        tree = ast.parse((ROOT / rel).read_text())
        mods = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        mods += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        assert all(m == "__future__" for m in mods), (rel, mods)


@pytest.mark.parametrize("module", ["solver.specimen", "solver.dispatch", "solver.ball_joint",
                                    "solver.winkler", "solver.linear", "rig.tick_loop"])
def test_each_specimen_module_imports_first_without_a_circle(module):
    """Imported first in a fresh interpreter, each module loads (a circle would fail on a
    partially initialised module)."""
    subprocess.run([sys.executable, "-c", f"import {module}"], check=True, cwd=ROOT)


def test_bsj_joint_wraps_a_linear_foam():
    """The BSJ coupling is not tied to the Winkler bed: around a linear foam with a
    rotational stiffness it carries at most the joint's Coulomb torque mu_j |F| r."""
    K = np.diag([1e6, 1e6, 5e6, 50.0, 50.0, 50.0])
    K[2, 4] = K[4, 2] = 2e3          # axial load tilts the cage
    sp = Specimen(LinearFoam(K), FixtureCoupling("bsj", joint_height_m=0.01,
                                                 joint_friction=0.1))
    w = sp.respond(np.array([0.0, 0.0, -1e-4, 0.0, 0.0, 0.0]))
    cap = 0.1 * np.linalg.norm(w[:3]) * sp.fixture.ball_radius_m
    assert w[2] > 0 and np.hypot(w[3], w[4]) <= cap * (1 + 1e-9)
    assert abs(sp.state().fields["joint_tilt_rad"][1]) > 0.0


class StiffeningProxy:
    """A host-solved foam for the test: Fz = k s + k3 s^2 on the cage's descent s,
    linear elsewhere; seen by the kernel only through its tangent proxy."""

    name = "stiffening-proxy"
    kind = FOAM_PROXY
    weak_side = -1

    def __init__(self, trust_m):
        self.K = default_linear_stiffness()
        self.k3 = 4e9           # N/m^2: doubles the axial stiffness at ~0.3 mm
        self.trust_m = trust_m
        self.solves = 0

    def exact(self, p):
        w = -self.K @ p
        s = max(-p[2], 0.0)
        w[2] += self.k3 * s * s
        K = self.K.copy()
        K[2, 2] += 2 * self.k3 * s
        return w, K

    def parameters(self):
        return np.zeros(0)

    def initial_state(self):
        b = np.zeros(NX_STATE)
        self.resolve(b, np.zeros(6))
        self.solves = 0
        return b

    def resolve(self, block, cage_pose):
        w, K = self.exact(cage_pose)
        block[X_P0:X_P0 + 6] = cage_pose
        block[X_W0:X_W0 + 6] = w
        block[X_K:X_K + 36] = K.ravel()
        block[X_TRUST_T] = self.trust_m
        block[X_TRUST_R] = 1e-3
        self.solves += 1

    def fields_of(self, block):
        return {}

    def describe(self):
        return {"name": self.name}


def test_status_resolve_triggers_resolve_in_the_rig():
    """A run on a host-solved foam: the tick loop's STATUS_RESOLVE makes the rig call
    resolve(), so the peak subsidence is the exact one (k s + k3 s^2 = F) to within
    the proxy's error over its trust region; without re-solves it would be the
    linear k s = F (far off)."""
    from protocols.sop import run_sop
    foam = StiffeningProxy(trust_m=2e-5)
    register("test-stiffening-proxy", lambda family, fixture, **kw: Specimen(foam, FixtureCoupling("fc")))
    seen = {}
    s = run_sop("fc", specimen="test-stiffening-proxy", speedup=50.0,
                engine_hook=lambda e: seen.setdefault("rig", e.rig))
    assert seen["rig"].m.resolves > 10 and foam.solves >= seen["rig"].m.resolves
    # FC: the five other axes hold zero load, so the equilibrium is W(p) = (0, 0, F, 0, 0, 0)
    s_exact = _descent(foam, s["peak_force_n"]) - _descent(foam, 10.0)
    s_linear = (np.linalg.inv(foam.K)[2, 2] * (s["peak_force_n"] - 10.0))
    # tangent extrapolation error over a 20 um region: k3 d^2 = 1.6 N of 4 kN
    assert s["axial_subsidence_mm"] * 1e-3 == pytest.approx(s_exact, rel=2e-3)
    assert abs(s_exact - s_linear) > 0.1 * s_exact


def _descent(foam, force_n):
    """Cage descent (m) where the stiffening foam carries force_n with zero off-axis load."""
    p = np.zeros(6)
    target = np.array([0.0, 0.0, force_n, 0.0, 0.0, 0.0])
    for _ in range(50):
        w, K = foam.exact(p)
        p += np.linalg.solve(K, w - target)
    return -p[2]


def test_registry_names_and_refuses_unknown():
    from solver.errors import SpecimenError
    with pytest.raises(SpecimenError, match="specimen"):
        make("nope")
    assert isinstance(make("winkler"), Specimen)
    assert codes.STATUS_RESOLVE not in (codes.STATUS_OK, codes.STATUS_FAILED)
