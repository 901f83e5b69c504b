"""The cage force ramp on the foam sandwich: the study's FE set-up and its variants."""
import math

import numpy as np
import pytest

from solver.sph.drivers import cage_force_ramp
from solver.sph.numerics import Numerics

FREE = (False,) * 6
NO_ROTATION = (True, True, False, True, True, True)


def _tilt_about_y_deg(body) -> float:
    R = body.rotation
    return math.degrees(math.atan2(R[0, 2], R[2, 2]))


# 6 particles per edge (3.7 mm spacing, the rig's smallest SPH specimen): coarse,
# but enough for the directions and balances checked here, at a third of the cost
# of 8 per edge (cost ~ particles x steps ~ N^4; CI time); 1500 N takes the
# 20 PCF half past yield.
RAMP = dict(max_force=1500.0, family="CF-Issa", resolution=6, edge=22.4e-3, samples=10)


@pytest.fixture(scope="module")
def ramps():
    return {"free": cage_force_ramp(locked=FREE, **RAMP),
            "no_rotation": cage_force_ramp(locked=NO_ROTATION, **RAMP)}


def test_free_cage_tilts_into_the_weaker_foam(ramps):
    _check_free_tilt(ramps["free"])


def test_free_cage_tilts_so_under_the_consistent_form():
    """The energy-consistent momentum form (forces.py) passes the same checks (measured
    tilt in README's SPH section, "The energy-consistent momentum form")."""
    num = Numerics.from_defaults(momentum_form="consistent")
    _check_free_tilt(cage_force_ramp(locked=FREE, numerics=num, **RAMP))


def _check_free_tilt(r):
    body = r.sim.bodies[0]
    # 20 PCF lies at x < 0 (default weak_side): lowering that edge is a negative
    # rotation about y. Measured: -1.03 deg at 6 per edge; a symmetric block stays
    # below 1e-6 deg (tests/test_study.py), so half a degree is the weak side's doing.
    assert _tilt_about_y_deg(body) < -0.5
    # Quasi-static: the foam carries the applied load (contact Fz within 5 %) and no
    # moment (free rotation), and the kinetic energy stays small.
    w = np.asarray(r.history.arrays()["wrench"][-1])
    assert w[2] == pytest.approx(1500.0, rel=0.05)
    assert abs(w[4]) < 0.05 * 1500.0 * 6e-3   # < 5 % of F times the half-footprint
    assert r.max_ke_ratio < 0.1


def test_locked_rotation_holds_and_carries_a_moment(ramps):
    locked, free = ramps["no_rotation"], ramps["free"]
    body = locked.sim.bodies[0]
    np.testing.assert_allclose(body.rotation, np.eye(3), atol=1e-12)
    w = np.asarray(locked.history.arrays()["wrench"][-1])
    # The weak side pushes back less, so the foam's moment about y tries to tilt the
    # cage into it: the lock carries that moment.
    assert abs(w[4]) > 0.1
    # Freeing the rotation lets the cage sink at least as far (fewer constraints).
    assert -free.sim.bodies[0].position[2] >= -body.position[2] * 0.99
