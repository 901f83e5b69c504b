"""The bone-marrow prism's random mix (solver/sph/mixing.py): realised shares, and how
its bone hangs together by contact (site percolation) and within the SPH kernel."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from solver.sph.geometry import indentation_prism
from solver.sph.mixing import SC_SITE_THRESHOLD, connectivity, kicked_at_rest
from solver.sph.numerics import Numerics

KERNEL_DX = 2.0 * Numerics.from_defaults().h_factor


def _prism(n, bone, seed=0):
    m = indentation_prism(n, "SB-CF-187", 1.0 - bone, seed)
    return m, m.particles.mat == 0


@pytest.mark.parametrize("bone", [0.18, 0.28])
def test_the_mix_draws_exactly_the_asked_marrow_count(bone):
    m, is_bone = _prism(8, bone, seed=3)
    n = is_bone.size
    assert n == 8 * 8 * 16
    assert int((~is_bone).sum()) == int(round((1.0 - bone) * n))


def test_by_contact_the_study_bone_shares_are_islands_and_a_dense_mix_spans():
    """Simple-cubic site percolation: below 0.3116 no cluster crosses a large lattice
    (16 x 16 x 32 sites: at 0.18 the largest holds a few per cent of the bone), well
    above it one cluster holds nearly all of it."""
    for bone in (0.18, 0.28):
        assert bone < SC_SITE_THRESHOLD
        m, is_bone = _prism(16, bone)
        c = connectivity(m.particles.x, is_bone, m.dx, 1.0)
        assert not c.spans and c.largest_share < 0.1
    m, is_bone = _prism(16, 0.6)
    c = connectivity(m.particles.x, is_bone, m.dx, 1.0)
    assert c.spans and c.largest_share > 0.95


def test_within_the_kernel_the_bone_is_one_network_with_the_expected_partners():
    """Within the support 2h (2.6 dx) an 18 % bone draw is one spanning network, and
    each bone particle's bone partners are, on average, its lattice sites in range times
    the share of the other particles that are bone (a draw without replacement)."""
    m, is_bone = _prism(16, 0.18)
    c = connectivity(m.particles.x, is_bone, m.dx, KERNEL_DX)
    assert c.spans and c.largest_share == 1.0
    x = m.particles.x
    tree = cKDTree(x)
    sites = np.array([len(v) - 1 for v in
                      tree.query_ball_point(x[is_bone], KERNEL_DX * m.dx * (1 + 1e-9))])
    nb = int(is_bone.sum())
    expected = sites.mean() * (nb - 1) / (is_bone.size - 1)
    # 1475 bone particles with ~12 partners each: the mean's sampling spread is ~1 %
    assert c.neighbours == pytest.approx(expected, rel=0.04)


def test_a_radius_that_is_not_positive_is_refused():
    m, is_bone = _prism(6, 0.28)
    with pytest.raises(ValueError, match="radius_dx"):
        connectivity(m.particles.x, is_bone, m.dx, 0.0)


def test_the_marrow_mix_is_stable_at_rest_only_under_the_volume_form():
    """Marrow (1000 kg/m^3) against SB-CF-187 bone (312): under the mass form a round-off
    disturbance grows about 2.7e6-fold from step 500 to 1500 (a mode of the pair
    forces between unequal masses, whatever the time step); under the volume form
    (Hu & Adams 2006) it decays, as it does in the one-density prism."""
    # the 28 % bone prism at 6 per 10 mm, kinetic energy after 500 and 1500 steps
    _, grow, stopped = kicked_at_rest(6, 0.72, "mass", 1500, 500)
    assert stopped is None and grow[-1] > 1e3 * grow[0]
    _, calm, stopped = kicked_at_rest(6, 0.72, "volume", 1500, 500)
    assert stopped is None and calm[-1] < calm[0]


def test_a_marrow_indentation_takes_the_volume_form_unless_told():
    from solver.sph.drivers import indentation_numerics
    assert indentation_numerics(0.72).momentum_form == "volume"
    assert indentation_numerics(0.0).momentum_form == "mass"
    told = Numerics.from_defaults(momentum_form="mass")
    assert indentation_numerics(0.72, told) is told


def test_an_unknown_momentum_form_is_refused_by_name():
    from solver.sph.errors import SPHInputError
    with pytest.raises(SPHInputError, match="momentum_form"):
        Numerics.from_defaults(momentum_form="energy")


def _unequal_pair(q, m0, m1, r0, r1, h=1.3e-3, dp=1e-3):
    """Two particles q h apart on x, at rest, stress-free, masses m0, m1 (kg), each
    carrying an artificial stress R / rho^2 of xx component r0, r1 (Pa m^6 / kg^2): the
    volume-form pair pass's accelerations (2, 3) (m/s^2)."""
    from solver.sph import neighbours
    from solver.sph.forces import accelerations
    x = np.array([[0.0, 0.0, 0.0], [q * h, 0.0, 0.0]])
    _, nl = neighbours.build(x, h, 0.0)
    rstress = np.zeros((2, 6))
    rstress[:, 0] = r0, r1
    acc = np.zeros((2, 3))
    accelerations(x, np.zeros((2, 3)), np.array([m0, m1]), np.array([312.0, 1000.0]),
                  np.full(2, h), np.full(2, dp), np.zeros((2, 6)), rstress,
                  np.ones(2, dtype=np.bool_), np.full(2, 50.0), nl, 1.0, 1.0, 4, acc,
                  volume=True)
    return acc


@pytest.mark.parametrize("q", [0.3, 0.77, 1.4])
def test_under_the_volume_form_the_artificial_stress_is_weighted_as_the_stress(q):
    """The pair force of the volume form is (V_i^2 sigma_i + V_j^2 sigma_j) . grad W; its
    artificial stress (R / rho^2 stored) must enter the same way,
    (m_i^2 R_i + m_j^2 R_j) f^4 . grad W, not with the mass form's m_i m_j (R_i + R_j).
    R is linear in the stress, so the mass-form weights made it a tensile-side
    stiffness with the mass form's mismatch: in the 28 % bone mix the marrow grew a
    pair mode at about +6 per ms in kinetic energy wherever it was in tension, the
    indenter held or not, at half the Courant number alike, and without the
    artificial stress it decayed (benchmarks/results/indent_marrow_growth_s9_*.json).
    Closed form for a pair on x: m_0 a_0x = -(m_0^2 R_0 + m_1^2 R_1) f^4 F d, with
    F = (1/r) dW/dr (held at its peak below q = 1/2), f = W(q) / W(dp / h)."""
    from solver.sph.kernel import dw_dr_over_r_momentum, w
    h, dp = 1.3e-3, 1e-3
    m0, m1 = 312.0 * dp ** 3, 1000.0 * dp ** 3          # bone and marrow particles
    r0, r1 = -2e-2, -1e-3        # the bone particle in more tension
    a = _unequal_pair(q, m0, m1, r0, r1, h, dp)
    f4 = (w(q, 1.0) / w(dp / h, 1.0)) ** 4
    force = -(m0 ** 2 * r0 + m1 ** 2 * r1) * f4 * dw_dr_over_r_momentum(q, 1.0 / h) * q * h
    assert m0 * a[0, 0] == pytest.approx(force, rel=1e-12)
    assert m1 * a[1, 0] == pytest.approx(-force, rel=1e-12)       # momentum, pair by pair
    assert np.abs(a[:, 1:]).max() == 0.0
    # the mass form's weights gave another force (here 2.2x the right one) ...
    old = -m0 * m1 * (r0 + r1) * f4 * dw_dr_over_r_momentum(q, 1.0 / h) * q * h
    assert abs(old - force) > 0.1 * abs(force)
    # ... and for equal masses both are the same force, to the bit
    same = _unequal_pair(q, m1, m1, r0, r1, h, dp)
    assert m1 * same[0, 0] == pytest.approx(-(m1 * m1 * (r0 + r1)) * f4
                                            * dw_dr_over_r_momentum(q, 1.0 / h) * q * h,
                                            rel=1e-12)
