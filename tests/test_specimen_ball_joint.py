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
