"""BSJ coupling: the joint transmits at most its Coulomb friction torque."""
import numpy as np
import pytest

from solver.codes import S_J_PHI as S_PHI
from solver.factory import winkler as build
from solver.fixtures import FixtureCoupling


def loaded_bsj(mu, depth_m=1.2e-3, length=0.127):
    sp = build("CF-Issa", FixtureCoupling("bsj", joint_height_m=length, joint_friction=mu))
    p = np.zeros(6)
    for z in np.linspace(0.0, -depth_m, 25)[1:]:
        p[2] = z
        w = sp.respond(p)
    return sp, w


@pytest.mark.parametrize("mu", [0.0, 0.08, 0.3])
def test_joint_moment_never_exceeds_friction_torque(mu):
    sp, w = loaded_bsj(mu)
    cap = mu * np.linalg.norm(w[:3]) * sp.fixture.ball_radius_m
    assert np.hypot(w[3], w[4]) <= cap * (1 + 1e-9) + 1e-9


def test_frictionless_joint_carries_no_moment_and_tilts_the_cage_more():
    free, w0 = loaded_bsj(0.0)
    stuck, _ = loaded_bsj(0.3)
    assert abs(w0[4]) < 1e-6
    # tilting into the weak (x < 0) side is ry < 0; friction holds it back
    assert free.arrays[S_PHI + 1] < stuck.arrays[S_PHI + 1] <= 0.0


def test_tilt_needs_the_cage_bottom_to_slide():
    """The ball centre is held: a cage tilt phi moves its bottom by -L phi in x, which
    the foam resists laterally (the rig reads that force as Fx)."""
    sp, w = loaded_bsj(0.0)
    phi = sp.arrays[S_PHI + 1]
    cage = sp.state().cage_pose
    assert cage[0] == pytest.approx(-0.127 * phi, rel=1e-9)
    assert np.sign(w[0]) == np.sign(phi) and abs(w[0]) > 0.0


@pytest.mark.parametrize("name", ["winkler", "macro"])
@pytest.mark.parametrize("mu", [0.05, 0.15])
def test_carried_jacobian_and_predictor_land_on_the_fresh_newton_root(name, mu):
    """The per-tick solve starts from the last tilt plus its last change and uses the
    foam Jacobian carried from earlier ticks; started cold instead (no predictor, the
    Jacobian re-measured by finite differences) it must reach the same root. Both
    are converged to the stated moment tolerance (1e-6 |F| L); in stick the joint's
    stiffness mu |F| r / 1e-4 rad makes that 1e-9 rad of tilt, and the foam's
    tilt stiffness (~200 N.m/rad) bounds a slipping joint's root to 2e-7 rad."""
    from solver.codes import S_J_JOK, S_J_STEP
    from solver.factory import make
    sp = make(name, "CF-Issa", FixtureCoupling("bsj", joint_height_m=0.010, joint_friction=mu))
    p = np.zeros(6)
    for z in np.linspace(0.0, -1.5e-3, 400)[1:]:
        p[2] = z
        sp.respond(p)
    p[2] -= 4e-6
    cold = sp.arrays.copy()
    cold[S_J_STEP:S_J_STEP + 2] = 0.0
    cold[S_J_JOK] = 0.0
    sp.respond(p)
    warm_phi = sp.arrays[S_PHI:S_PHI + 2].copy()
    sp.arrays[:] = cold
    sp.respond(p)
    assert np.abs(sp.arrays[S_PHI:S_PHI + 2] - warm_phi).max() < 2e-7
    assert abs(warm_phi[1]) > 1e-5 or mu > 0.1     # a tilt is there to find


def test_an_unbalanceable_tick_fails_with_a_diagnosis_and_keeps_the_last_state():
    """A pushrod tilted 0.1 rad within one tick, frictionless joint: the bedded cage
    would have to swing back 0.1 rad relative to the pushrod, 100 of the solve's 1 mrad
    steps and more than its 30: the kernel says so and commits nothing."""
    from solver.errors import SpecimenError
    sp, _ = loaded_bsj(0.0)
    before = sp.arrays.copy()
    p = sp._pose.copy()
    p[4] = 0.1
    with pytest.raises(SpecimenError, match="BSJ joint: no cage tilt balances"):
        sp.respond(p)
    from solver.codes import NS_HEAD, S_CAGE
    block = sp.foam_block()
    assert np.array_equal(block, before[NS_HEAD:NS_HEAD + block.size])
    assert np.array_equal(sp.arrays[S_CAGE:S_CAGE + 6], before[S_CAGE:S_CAGE + 6])


@pytest.mark.parametrize("name", ["winkler", "macro"])
def test_the_trial_copy_holds_only_what_is_put_back(name):
    """The joint solve copies only the cage pose and the foam block before its trials
    (what a trial's commit writes and is put back from): the copy's other entries
    filled with NaN change nothing, to the bit, along a load path on which trials
    were rejected and put back (the foam Jacobian was measured, S_J_JOK = 1)."""
    from solver.codes import NS_HEAD, P_SCRATCH, S_J_JOK, SC_COPY
    from solver.factory import make
    runs = []
    for poison in (False, True):
        sp = make(name, "CF-Issa", FixtureCoupling("bsj", joint_height_m=0.010,
                                                   joint_friction=0.08))
        bak = int(sp.par[P_SCRATCH]) + SC_COPY
        if poison:
            sp.arrays[bak + 6:bak + NS_HEAD] = np.nan
        p = np.zeros(6)
        out = []
        for z in np.linspace(0.0, -1.5e-3, 120)[1:]:
            p[2] = z
            p[0] = 0.2 * z
            out.append(sp.respond(p).tobytes())
        live = sp.arrays[:int(sp.par[P_SCRATCH])]
        assert np.all(np.isfinite(live)) and sp.arrays[S_J_JOK] == 1.0
        runs.append((out, live.tobytes()))
    assert runs[0] == runs[1]
