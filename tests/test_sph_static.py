"""The static re-solve prototype (solver/sph/static.py): the residual at an explicit
equilibrium, its Jacobian, and the Newton-Krylov solve against the explicit hold.
6 particles per edge (216 particles): the smallest the rig's SPH specimen takes."""
import copy

import numpy as np
import pytest

from solver.factory import make
from solver.fixtures import FixtureCoupling
from solver.sph.errors import SPHInputError
from solver.sph.static import StaticResidual, hold_windows, newton_krylov

DEPTH_M = 60e-6         # committed cage depth: elastic (the foam yields near 1.5 kN)
STEP_M = 30e-6          # the re-solve increment, within the rig's trust radii (10-200 um)
HOLD_WINDOWS = 8


def pose_z(z):
    return np.array([0.0, 0.0, z, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def committed():
    """FC specimen pressed 60 um (the default settle test), then held 8 more windows."""
    foam = make("sph", "CF-Issa", FixtureCoupling("fc"), resolution=6).foam
    with foam.sim.threads():
        foam._equilibrate(pose_z(-DEPTH_M))
        windows = hold_windows(foam, HOLD_WINDOWS)
    return foam, windows


def residual_at(foam, pose):
    f = copy.deepcopy(foam)
    res = StaticResidual(f.sim, f.body, pose)
    return f, res


def test_the_residual_vanishes_at_the_explicit_equilibrium_and_gives_its_wrench(committed):
    """After 8 hold windows the explicit state is in equilibrium to the hold's accuracy:
    |r|_2 over all 216 particles is below 1 % of the cage load (the settle tolerance;
    measured 0.44 %: 1.6 N of 358 N), and the cage wrench of r's contact part is the
    last window mean's within 1 % (measured 0.04 %; the explicit Fx of -0.3 N is its
    kinetic friction, which the frictionless residual does not have, so Fx is held to
    1 N). The same state with the cage 30 um deeper is far from equilibrium (the cage
    pushed into the foam at rest: |r| several times the load), so the bound can fail."""
    foam, windows = committed
    f, res = residual_at(foam, np.concatenate([foam.body.position, [0.0, 0.0, 0.0]]))
    r, sc = res.evaluate(np.zeros((res.n, 3)))
    w = res.wrench(sc)
    fz = windows[-1][2]
    assert fz > 100.0
    assert np.linalg.norm(r) < 0.01 * fz
    assert w[2] == pytest.approx(fz, rel=0.01)
    assert abs(w[0]) < 1.0 and abs(w[1]) < 1.0
    _, deeper = residual_at(foam, pose_z(-DEPTH_M - STEP_M))
    assert np.linalg.norm(deeper(np.zeros((res.n, 3)))) > 1.0 * fz


def test_a_trial_evaluation_leaves_the_committed_state_alone(committed):
    foam, _ = committed
    f, res = residual_at(foam, pose_z(-DEPTH_M - STEP_M))
    p = f.sim.p
    before = {k: getattr(p, k).copy() for k in ("x", "v", "sig", "state", "rho", "h", "eint")}
    rng = np.random.default_rng(0)
    for _ in range(3):
        res(1e-6 * rng.standard_normal((res.n, 3)))
    for k, a in before.items():
        assert np.array_equal(getattr(p, k), a), k
    assert np.array_equal(f.body.position, foam.body.position)


def test_bad_static_input_is_named(committed):
    foam, _ = committed
    f = copy.deepcopy(foam)
    with pytest.raises(SPHInputError, match="static.friction"):
        StaticResidual(f.sim, f.body, pose_z(-DEPTH_M), friction="coulomb")
    res = StaticResidual(f.sim, f.body, pose_z(-DEPTH_M))
    big = np.zeros((res.n, 3))
    big[0, 2] = res.nl.skin           # past half the neighbour skin: pairs could be missing
    with pytest.raises(SPHInputError, match="half the neighbour skin"):
        res(big)


def test_the_elastic_jacobian_is_symmetric_and_negative(committed):
    """An elastic solid's stiffness is symmetric and positive definite, so J = dr/du is
    symmetric and v.Jv < 0. The corrected-gradient SPH operator is symmetric only
    approximately: for smooth fields the skew part w.Jv - v.Jw is measured at <= 0.3 %
    of sqrt(|v.Jv| |w.Jw|) (central differences, 1e-8 m; the same at 1e-7 m): the bound
    is 1 %. (Random fields excite the near-zero-energy modes, where it is ~50 %.)"""
    foam, _ = committed
    f, res = residual_at(foam, np.concatenate([foam.body.position, [0.0, 0.0, 0.0]]))
    _, sc = res.evaluate(np.zeros((res.n, 3)))
    x, edge = res.x0, foam.options.edge_m
    zero = 0.0 * x[:, 0]
    fields = [np.stack([np.sin(np.pi * x[:, 0] / edge), zero, zero], 1),
              np.stack([zero, np.cos(np.pi * x[:, 1] / edge), np.sin(np.pi * x[:, 2] / edge)], 1),
              np.stack([x[:, 2] / edge, x[:, 0] / edge, x[:, 1] * x[:, 2] / edge ** 2], 1)]
    e = 1e-8

    def jac(v):
        # the contact set held: the derivative of one smooth piece
        return (res(e * v, sc["active"]) - res(-e * v, sc["active"])).ravel() / (2 * e)

    jv = [jac(v) for v in fields]
    for a in range(3):
        assert fields[a].ravel() @ jv[a] < 0.0
        for b in range(a + 1, 3):
            s = np.sqrt(abs(fields[a].ravel() @ jv[a]) * abs(fields[b].ravel() @ jv[b]))
            skew = fields[b].ravel() @ jv[a] - fields[a].ravel() @ jv[b]
            assert abs(skew) < 0.01 * s


@pytest.mark.parametrize("precondition", [False, True])
def test_newton_krylov_reproduces_the_explicit_wrench(committed, precondition):
    """From the committed state the cage goes 30 um deeper: the static solve's Fz is the
    explicit hold's after 8 more windows (its reference) within 3 % (the trust-region
    test's relative tolerance; measured -1.0 % at rtol 5e-3, -1.3 % converged, where the
    explicit default settle test stops +3.2 % high and its windows still fall), and the
    committed state takes the answer: its residual is then small."""
    foam, windows = committed
    ref = copy.deepcopy(foam)
    with ref.sim.threads():
        ref._equilibrate(pose_z(-DEPTH_M - STEP_M))
        fz_ref = hold_windows(ref, HOLD_WINDOWS)[-1][2]
    f, res = residual_at(foam, pose_z(-DEPTH_M - STEP_M))
    out = newton_krylov(res, precondition=precondition, rtol=5e-3, shift=0.1)
    assert out.converged and out.residual_n <= 5e-3 * abs(out.wrench[2])
    assert out.wrench[2] == pytest.approx(fz_ref, rel=0.03)
    assert out.wrench[2] > 1.3 * windows[-1][2]          # 90 um against 60 um deep
    res.commit(out.u)
    assert np.array_equal(f.body.position, pose_z(-DEPTH_M - STEP_M)[:3])
    again = StaticResidual(f.sim, f.body, pose_z(-DEPTH_M - STEP_M))
    r, sc = again.evaluate(np.zeros((again.n, 3)))
    assert np.linalg.norm(r) < 0.01 * out.wrench[2]
    assert again.wrench(sc)[2] == pytest.approx(out.wrench[2], rel=0.005)
