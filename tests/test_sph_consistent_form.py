"""The energy-consistent momentum form (`momentum_form = "consistent"`, forces.py).

Its pair force m_i a_i = sum_j V_i V_j (sigma_i B_i + sigma_j B_j) . grad_i W_ij is minus
the derivative, with respect to v_i, of the stress power sum_i V_i sigma_i : L_i, L the
corrected velocity gradient (B its correction); that power is linear in the velocities,
so sum_i f_i . v_i = -sum_i V_i sigma_i : L_i exactly (Euler), including the wall images,
whose velocities are linear in their parents' at fixed walls: the closed-form check here.
Tolerances: the sums have ~10^4-10^5 terms of mixed sign in double precision, so a few
1e-14 of their absolute sum is round-off (measured 6e-17); 1e-12 leaves room and is ten
orders below the mass form's mismatch (measured 0.019 of the absolute sum in the box,
17 % of the power; 0.037 and 37 % without walls).
"""
import numpy as np
import pytest

from solver.materials import LinearElastic
from solver.sph import Simulation, Wall, block
from solver.sph.kernel import dw_dr_over_r_inv
from solver.sph.numerics import Numerics

MAT = LinearElastic(name="elastic", youngs_modulus_pa=50e6, poisson_ratio=0.3,
                    density_kg_m3=1000.0)
#: stress and viscosity only: the artificial stress and the viscosity stay the mass form's
NO_ARTIFICIAL = dict(alpha=0.0, beta=0.0, artificial_stress=0.0)


def _specimen(form: str, walls: bool, jitter: float = 0.15, seed: int = 3, n: int = 6):
    """A jittered n^3 elastic block (6 mm), in a closed six-wall box (so every particle
    near an edge or a corner of it has two or three walls) or free, with random
    velocities and a random stress; the stress pass run once with dt = 0 (nothing moves,
    the stress stays what it was set to), so L, B and the rows are those of this state."""
    size = 6e-3
    m = block((size,) * 3, n, [MAT], walls="five" if walls else "none", friction=0.0)
    rng = np.random.default_rng(seed)
    dx = size / n
    p = m.particles
    p.x += rng.uniform(-jitter, jitter, size=p.x.shape) * dx
    p.v[:] = rng.normal(0.0, 0.3, size=p.v.shape)
    # a moderate random stress (1 MPa): symmetric, any sign
    p.sig[:] = rng.normal(0.0, 1e6, size=p.sig.shape)
    ws = m.walls + [Wall(m.hi, (0, 0, -1), 0.0, name="top")] if walls else []
    sim = Simulation(p, m.table, walls=ws, domain=m.domain,
                     numerics=Numerics.from_defaults(momentum_form=form, **NO_ARTIFICIAL))
    sig = sim.p.sig.copy()
    sim._update_stress(0.0)
    np.testing.assert_array_equal(sim.p.sig, sig)
    sim._pair_forces()
    return sim


def _powers(sim):
    """(sum_i f_i . v_i over pairs and wall images, -sum_i V_i sigma_i : L_i, and the
    absolute sum of the latter's terms), W."""
    p = sim.p
    acc = sim.acc + sim.aw.sum(axis=1)
    force_power = float(np.sum(p.mass[:, None] * acc * p.v))
    s = p.sig
    L = sim.L.reshape(-1, 3, 3)
    voigt = ((0, 3, 5), (3, 1, 4), (5, 4, 2))
    sig = s[:, np.array(voigt)]                             # (n, 3, 3)
    terms = p.mass / p.rho * np.einsum("nab,nab->n", sig, L)
    return force_power, -float(terms.sum()), float(np.abs(terms).sum())


def test_pair_forces_are_the_stress_powers_partner_with_edge_and_corner_images():
    sim = _specimen("consistent", walls=True)
    g = sim.ghosts
    # the box has images across one, two and three walls
    assert (g.wall2 >= 0).any() and (g.wall3 >= 0).any()
    fv, stress_power, scale = _powers(sim)
    assert abs(fv - stress_power) < 1e-12 * scale, (fv, stress_power, scale)


def test_the_mass_form_is_not_the_partner():
    """The same state under the default (mass) form: the balance fails, by far (so the
    check above can fail)."""
    sim = _specimen("mass", walls=True)
    fv, stress_power, scale = _powers(sim)
    assert abs(fv - stress_power) > 1e-3 * scale, (fv, stress_power, scale)


def test_consistent_form_keeps_linear_momentum_without_walls():
    sim = _specimen("consistent", walls=False)
    f = sim.p.mass[:, None] * sim.acc
    # each pair's force is applied to both sides with opposite signs: round-off only
    assert np.abs(f.sum(axis=0)).max() < 1e-13 * np.abs(f).sum()
    fv, stress_power, scale = _powers(sim)
    assert abs(fv - stress_power) < 1e-12 * scale


def _lattice_moment(h_factor: float) -> float:
    """The interior lattice moment m = -sum_j V_j F(r_j) x_j^2 / dx^3 ... of the simple
    cubic lattice (dx = 1) for the Wendland C2 kernel at h = h_factor dx: M = m I, and
    the corrected gradient's B = I / m in the interior."""
    g = np.arange(-4, 5)
    off = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T.astype(float)
    r = np.linalg.norm(off, axis=1)
    off, r = off[(r > 0) & (r < 2 * h_factor)], r[(r > 0) & (r < 2 * h_factor)]
    F = np.array([dw_dr_over_r_inv(q, 1.0 / h_factor) for q in r / h_factor])
    return float(-(F * off[:, 0] ** 2).sum())


@pytest.mark.parametrize("form, expected", [("consistent", 1.0), ("mass", None)])
def test_interior_divergence_of_a_linear_stress(form, expected):
    """A stress sigma_xx = a + b x on a regular lattice in a closed box: interior
    particles (full support) get m_i a_i / V_i = b e_x, exactly, under the consistent
    form (B = I / m undoes the lattice moment m), and m b e_x under the mass form; a
    uniform stress (b = 0) gives no force on them."""
    m_lat = _lattice_moment(1.3)
    # the measured moment of our kernel (Wendland C2, h = 1.3 dx): B_interior = 1.0216 I
    assert m_lat == pytest.approx(0.978896, abs=1e-6)
    n = 10
    size = 10e-3
    m = block((size,) * 3, n, [MAT], walls="five", friction=0.0)
    p = m.particles
    a, b = -2e6, 3e8                                    # Pa, Pa/m
    for slope in (0.0, b):
        p.sig[:] = 0.0
        p.sig[:, 0] = a + slope * p.x[:, 0]
        sim = Simulation(p.copy(), m.table, walls=m.walls + [Wall(m.hi, (0, 0, -1), 0.0)],
                         domain=m.domain,
                         numerics=Numerics.from_defaults(momentum_form=form, **NO_ARTIFICIAL))
        sim._update_stress(0.0)
        sim._pair_forces()
        q = sim.p
        reach = 2.0 * 1.3 * size / n
        inner = np.all((q.x - m.lo > reach) & (m.hi - q.x > reach), axis=1)
        assert inner.sum() >= 8
        div = (q.rho[:, None] * (sim.acc + sim.aw.sum(axis=1)))[inner]   # f / V = rho a
        want = (expected if expected is not None else m_lat) * slope
        # round-off of a ~80-term sum of a / dx-sized terms: 1e-9 of |a| / dx
        tol = 1e-9 * abs(a) / (size / n)
        np.testing.assert_allclose(div[:, 0], want, atol=tol)
        np.testing.assert_allclose(div[:, 1:], 0.0, atol=tol)


@pytest.mark.parametrize("squeeze", [1.0, 0.74])
def test_uniform_stress_in_a_closed_box_is_in_equilibrium(squeeze):
    """A regular lattice in six frictionless walls (squeezed along z by `squeeze`, h
    following the density, as the confined block at 30 % strain) under a uniform stress:
    under the consistent form every particle, at walls, edges and corners too, is in
    equilibrium (round-off: 1e-12 of sigma dx^2) and each wall carries exactly its
    sigma . A (the images complete the lattice, and B = M^-1 undoes its moment). The
    mass form with one image per wall leaves the edge and corner particles a net force
    (measured up to 0.26-0.32 sigma dx^2) and its images carry 0.83-0.89 of the load
    (the penalty makes up the rest in a run)."""
    n, size = 6, 8e-3
    dx = size / n
    sig = np.array([-0.4e6, -0.4e6, -1e6])                  # Pa, xx yy zz
    for form in ("consistent", "mass"):
        m = block((size,) * 3, n, [MAT], walls="five", friction=0.0)
        p = m.particles
        p.x[:, 2] = m.lo[2] + (p.x[:, 2] - m.lo[2]) * squeeze
        p.rho[:] = p.rho0 / squeeze
        p.h[:] = p.h0 * squeeze ** (1.0 / 3.0)
        hi = m.hi.copy()
        hi[2] = m.lo[2] + (m.hi[2] - m.lo[2]) * squeeze
        p.sig[:, :3] = sig
        sim = Simulation(p, m.table, walls=m.walls + [Wall(hi, (0, 0, -1), 0.0, name="top")],
                         domain=m.domain,
                         numerics=Numerics.from_defaults(momentum_form=form, **NO_ARTIFICIAL))
        sim._update_stress(0.0)
        sim._pair_forces()
        q = sim.p
        net = q.mass[:, None] * (sim.acc + sim.aw.sum(axis=1))
        on_wall = -(q.mass[:, None, None] * sim.aw).sum(axis=0)       # (wall, 3) N
        area = np.array([size * size, size * size * squeeze, size * size * squeeze,
                         size * size * squeeze, size * size * squeeze, size * size])
        normal = np.array([sig[2], sig[0], sig[0], sig[1], sig[1], sig[2]])
        # force on each wall along its inward normal over sigma_nn A (both negative
        # under compression): 1 is the exact share
        share = np.einsum("wk,wk->w", on_wall, [w.normal for w in sim.walls]) / (normal * area)
        if form == "consistent":
            assert np.abs(net).max() < 1e-12 * 1e6 * dx * dx
            np.testing.assert_allclose(share, 1.0, rtol=1e-12)
        else:
            assert np.abs(net).max() > 0.1 * 1e6 * dx * dx
            assert np.all(share < 0.9)
