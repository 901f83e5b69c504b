"""BSJ joint: a slipping joint carries exactly its Coulomb torque mu |F| r, and the
ASTM pushrod option reaches the specimen."""
import numpy as np
import pytest

from rig.commands import RigCommands
from solver.fixtures import FixtureCoupling
from solver.factory import make


def compressed_then_pushrod_tilted(mu, depth_m=1.2e-3, tilt_rad=0.01):
    sp = make("winkler", "CF-Issa", FixtureCoupling("bsj", joint_height_m=0.127,
                                                    joint_friction=mu))
    p = np.zeros(6)
    for z in np.linspace(0.0, -depth_m, 25)[1:]:
        p[2] = z
        sp.respond(p)
    for ry in np.linspace(0.0, tilt_rad, 21)[1:]:
        p[4] = ry
        w = sp.respond(p)
    return sp, w


@pytest.mark.parametrize("mu", [0.02, 0.08, 0.3])
def test_a_slipping_joint_carries_exactly_mu_times_the_force_magnitude_times_r(mu):
    """Compressed 1.2 mm (3.25 kN), then the pushrod tilts 0.01 rad in FE: the bedded
    cage stays nearly flat, so the ball turns in its socket (phi ~ -0.01 rad, far past
    the 1e-4 rad stick range) and the regularised Coulomb law clamps the joint torque
    to its cap mu |F| r exactly. |F| includes the lateral force of the bed (Fx = 9-63
    N against Fz = 3250 N: 0.4-19e-5 of the cap), hence the tight tolerance."""
    sp, w = compressed_then_pushrod_tilted(mu)
    assert sp.state().fields["joint_tilt_rad"][1] < -0.009
    r = sp.fixture.ball_radius_m
    assert abs(w[0]) > 1e-3 * w[2]               # the lateral force is there
    assert np.hypot(w[3], w[4]) == pytest.approx(mu * np.linalg.norm(w[:3]) * r, rel=1e-9)


def test_astm_pushrod_option_mounts_a_38_cm_pushrod():
    """ASTM F2267 asks for a pushrod of at least 38 cm; the study built 12.7 cm; the
    joint sits at the implant (10 mm, a socket on the cage top) unless told."""
    assert RigCommands.create("bsj").describe()["specimen"]["joint_height_m"] == 0.010
    rig = RigCommands.create("bsj", astm_pushrod=True)
    spec = rig.describe()["specimen"]
    assert spec["joint_height_m"] == 0.38 and spec["joint_position"] == "astm"
