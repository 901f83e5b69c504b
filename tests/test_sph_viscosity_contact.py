"""Monaghan artificial viscosity of one particle pair, and the Coulomb cap of the
contact law, against the formulas written out by hand."""
import math

import numpy as np
import pytest

from solver.sph.contact import contact_force
from solver.sph import neighbours
from solver.sph.forces import accelerations

SIGMA = 21.0 / (16.0 * math.pi)           # Wendland C2, 3D


def pair(u):
    """Two stress-free particles 1 mm apart on x, h = 1.3 mm, 2 mg each, rho 300,
    sound speed 500 m/s; particle 0 moves at u (m/s) along +x, towards particle 1."""
    x = np.array([[0.0, 0.0, 0.0], [1e-3, 0.0, 0.0]])
    v = np.array([[u, 0.0, 0.0], [0.0, 0.0, 0.0]])
    n = 2
    return dict(x=x, v=v, mass=np.full(n, 2e-6), rho=np.full(n, 300.0), h=np.full(n, 1.3e-3),
                srho2=np.zeros((n, 6)), csound=np.full(n, 500.0), dx0=np.full(n, 1e-3),
                rstress=np.zeros((n, 6)), has_r=np.zeros(n, dtype=np.bool_),
                nl=_pair_list(x, 1.3e-3))


def _pair_list(x, h):
    """The solver's half list of the two particles (kept in their order)."""
    order, nl = neighbours.build(x, h, 0.0)
    assert list(order) == [0, 1] and nl.index.size == 1
    return nl


def _acc(p, alpha, beta, acc):
    accelerations(p["x"], p["v"], p["mass"], p["rho"], p["h"], p["dx0"], p["srho2"],
                  p["rstress"], p["has_r"], p["csound"], p["nl"], alpha, beta, 4, acc)


def monaghan_acceleration_x(p, alpha, beta):
    """a_0 = -m_1 Pi_01 grad_0 W_01 (x), Pi = (-alpha c mu + beta mu^2) / rho with
    mu = h v.r / (r^2 + 0.01 h^2) (approaching: v.r < 0), grad W = F r with
    F = dW/dr / r = -5 sigma / h^5 (1 - q/2)^3 (Wendland C2)."""
    h, d = 1.3e-3, 1e-3
    rx = -d                                      # r = x_0 - x_1
    vr = p["v"][0, 0] * rx
    mu = h * vr / (d * d + 0.01 * h * h)
    pi = (-alpha * 500.0 * mu + beta * mu * mu) / 300.0
    q = d / h
    F = -5.0 * SIGMA / h ** 5 * (1.0 - q / 2.0) ** 3
    return -2e-6 * pi * F * rx


@pytest.mark.parametrize("alpha, beta", [(1.0, 0.0), (0.0, 2.0), (1.0, 2.0)])
def test_two_particle_viscosity_is_monaghans(alpha, beta):
    p = pair(2.0)
    acc = np.zeros((2, 3))
    _acc(p, alpha, beta, acc)
    expect = monaghan_acceleration_x(p, alpha, beta)
    assert expect < 0.0                           # it brakes the approach
    # fast-math reassociation moves the sum by round-off only
    assert acc[0, 0] == pytest.approx(expect, rel=1e-12)
    np.testing.assert_allclose(acc[1], -acc[0], rtol=1e-12)     # equal masses: momentum kept
    assert np.abs(acc[:, 1:]).max() == 0.0


def test_receding_particles_feel_no_viscosity():
    p = pair(-2.0)
    acc = np.ones((2, 3))
    _acc(p, 1.0, 2.0, acc)
    assert np.abs(acc).max() == 0.0


def test_contact_friction_is_capped_at_mu_times_the_whole_normal_force():
    """A particle sliding fast along a wall it presses with penalty force k g and a
    ghost push fb: the friction magnitude is mu (k g + fb) exactly (Coulomb), against
    the slip; the normal force is the penalty part only."""
    k, g, fb, mu, m, dt, eta = 1e6, 1e-6, 0.5, 0.3, 1e-6, 1e-7, 0.5
    fx, fy, fz, fn = contact_force(g, fb, 0.0, 0.0, 1.0, 2.0, 0.0, 0.0, k, 0.0, mu, m, dt, eta)
    assert fn == pytest.approx(k * g + fb, rel=1e-15)
    assert fz == pytest.approx(k * g, rel=1e-15)
    assert fx == pytest.approx(-mu * (k * g + fb), rel=1e-15) and fy == 0.0
    # slow slip: the force that stops it within 1/eta steps, eta m |v_t| / dt < mu F_n
    fx, _, _, _ = contact_force(g, fb, 0.0, 0.0, 1.0, 1e-4, 0.0, 0.0, k, 0.0, mu, m, dt, eta)
    assert fx == pytest.approx(-eta * m * 1e-4 / dt, rel=1e-12)
