"""Linear momentum is conserved without walls or bodies (pairwise antisymmetric forces).

An elastic block with a seeded random velocity field plus a drift: the pair
forces cancel exactly, so the total momentum may change only by round-off; the
bound 1e-9 of sum m |v| is six orders above double-precision round-off over
300 steps and far below any real force imbalance (a single unpaired pair term
would show at ~1e-3).
"""
import numpy as np

from solver.materials import LinearElastic
from solver.sph import Simulation, block


def test_momentum_conserved_without_walls():
    mat = LinearElastic(name="elastic", youngs_modulus_pa=50e6, poisson_ratio=0.3,
                        density_kg_m3=1000.0)
    m = block((6e-3,) * 3, 8, [mat], walls="none")
    rng = np.random.default_rng(7)
    m.particles.v[:] = rng.normal(0.0, 0.5, size=m.particles.v.shape) + np.array([0.3, 0.0, -0.2])
    sim = Simulation(m.particles, m.table, domain=m.domain)
    p0 = sim.momentum()
    scale = float(np.sum(sim.p.mass * np.linalg.norm(sim.p.v, axis=1)))
    sim.run(300)
    assert np.abs(sim.momentum() - p0).max() < 1e-9 * scale
    # the block really deformed: the random field has turned into stress
    assert np.abs(sim.p.sig).max() > 1e4


def test_artificial_stress_paths_agree_and_conserve_momentum():
    """The sparse scatter (few particles in tension) and the fused pair pass (many)
    add the same artificial-stress accelerations, pair by pair antisymmetric: the
    two must agree to round-off (1e-12 of the largest), and sum m a must vanish."""
    from solver.sph.forces import accelerations, accelerations_with_art, artificial_scatter

    mat = LinearElastic(name="elastic", youngs_modulus_pa=50e6, poisson_ratio=0.3,
                        density_kg_m3=1000.0)
    m = block((6e-3,) * 3, 8, [mat], walls="none")
    rng = np.random.default_rng(11)
    m.particles.x += rng.normal(0.0, 0.05 * m.particles.dx0[0], m.particles.x.shape)
    sim = Simulation(m.particles, m.table, domain=m.domain)
    p, num = sim.p, sim.num
    # a random stress with tension in about a quarter of the particles
    p.sig[:, :3] = rng.normal(-3e5, 3e5, (p.n, 3))
    p.sig[:, 3:] = rng.normal(0.0, 1e5, (p.n, 3))
    sim.update_stress(0.0)
    active = np.flatnonzero(sim.has_r)
    assert 0.1 * p.n < active.size < 0.9 * p.n
    args = (p.x, p.v, p.mass, p.rho, p.h)
    sparse = np.zeros((p.n, 3))
    accelerations(*args, sim.srho2, sim.csound, sim.nl.start, sim.nl.index, num.alpha, num.beta,
                  sparse)
    plain = sparse.copy()
    artificial_scatter(p.x, p.mass, p.h, p.dx0, sim.rstress, sim.has_r, active, sim.nl.start,
                       sim.nl.index, num.artificial_stress_exponent, sparse)
    fused = np.zeros((p.n, 3))
    accelerations_with_art(*args, p.dx0, sim.srho2, sim.rstress, sim.has_r, sim.csound,
                           sim.nl.start, sim.nl.index, num.alpha, num.beta,
                           num.artificial_stress_exponent, fused)
    scale = np.abs(fused).max()
    assert np.abs(sparse - plain).max() > 1e-3 * scale  # the artificial stress is there
    assert np.abs(sparse - fused).max() < 1e-12 * scale
    for a in (sparse, fused):
        assert np.abs((p.mass[:, None] * a).sum(axis=0)).max() < 1e-12 * scale * p.mass.sum()
