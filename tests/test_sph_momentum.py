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
