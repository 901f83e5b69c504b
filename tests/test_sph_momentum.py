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


def _reference_accelerations(p, srho2, rstress, has_r, csound, alpha, beta, n_exp):
    """The momentum equation of forces.py summed over every ordered pair (i, j), in
    numpy, from the formulas alone (no neighbour list, no pair reuse)."""
    sig = 21.0 / (16.0 * np.pi)
    r = p.x[:, None, :] - p.x[None, :, :]
    rr = (r ** 2).sum(axis=2)
    hij = 0.5 * (p.h[:, None] + p.h[None, :])
    q = np.sqrt(rr) / hij
    inside = (q < 2.0) & ~np.eye(p.n, dtype=bool)
    t = np.clip(1.0 - 0.5 * q, 0.0, None)
    # |dW/dr| held at its peak inside the inflection point q = 1/2 (kernel.py)
    slope = np.where(q < 0.5, 0.5 * 0.75 ** 3 / np.maximum(q, 1e-9), t ** 3)
    F = np.where(inside, -5.0 * sig / hij ** 5 * slope, 0.0)
    vr = np.minimum(0.0, ((p.v[:, None, :] - p.v[None, :, :]) * r).sum(axis=2))
    mu = hij * vr / (rr + 0.01 * hij ** 2)
    pi = ((-alpha * 0.5 * (csound[:, None] + csound[None, :]) * mu + beta * mu ** 2)
          / (0.5 * (p.rho[:, None] + p.rho[None, :])))
    dp = p.dx0 * p.h / p.h0                        # the current spacing
    qd = 0.5 * (dp[:, None] + dp[None, :]) / hij
    wq = t ** 4 * (2.0 * q + 1.0)
    wd = (1.0 - 0.5 * qd) ** 4 * (2.0 * qd + 1.0)
    f = np.where(has_r[:, None] | has_r[None, :], (wq / wd) ** n_exp, 0.0)
    voigt = [(0, 3, 5), (3, 1, 4), (5, 4, 2)]
    acc = np.zeros((p.n, 3))
    for a in range(3):
        for b in range(3):
            k = voigt[a][b]
            tab = srho2[:, None, k] + srho2[None, :, k] + f * (rstress[:, None, k]
                                                               + rstress[None, :, k])
            if a == b:
                tab = tab - pi
            acc[:, a] += (p.mass[None, :] * F * tab * r[:, :, b]).sum(axis=1)
    return acc


def test_half_list_pass_equals_the_pair_sum_and_conserves_momentum():
    """The half-list acceleration pass (each pair once, scattered to both sides by
    row chunks) equals the momentum equation summed over every ordered pair in numpy,
    stress, viscosity and artificial stress, to round-off (1e-12 of the largest),
    and sum m a vanishes. A random stress puts about a quarter of the particles in
    tension, a random velocity field turns the viscosity on."""
    from solver.sph.forces import accelerations, spacing

    mat = LinearElastic(name="elastic", youngs_modulus_pa=50e6, poisson_ratio=0.3,
                        density_kg_m3=1000.0)
    m = block((6e-3,) * 3, 8, [mat], walls="none")
    rng = np.random.default_rng(11)
    m.particles.x += rng.normal(0.0, 0.05 * m.particles.dx0[0], m.particles.x.shape)
    m.particles.v[:] = rng.normal(0.0, 0.5, m.particles.v.shape)
    sim = Simulation(m.particles, m.table, domain=m.domain)
    p, num = sim.p, sim.num
    p.sig[:, :3] = rng.normal(-3e5, 3e5, (p.n, 3))
    p.sig[:, 3:] = rng.normal(0.0, 1e5, (p.n, 3))
    sim.update_stress(0.0)
    assert 0.1 * p.n < np.count_nonzero(sim.has_r) < 0.9 * p.n
    acc = np.zeros((p.n, 3))
    accelerations(p.x, p.v, p.mass, p.rho, p.h, spacing(p.dx0, p.h, p.h0), sim.srho2,
                  sim.rstress, sim.has_r,
                  sim.csound, sim.nl, num.alpha, num.beta, num.artificial_stress_exponent, acc)
    ref = _reference_accelerations(p, sim.srho2, sim.rstress, sim.has_r, sim.csound, num.alpha,
                                   num.beta, num.artificial_stress_exponent)
    scale = np.abs(ref).max()
    assert np.abs(acc - ref).max() < 1e-12 * scale
    assert np.abs((p.mass[:, None] * acc).sum(axis=0)).max() < 1e-12 * scale * p.mass.sum()
    # the artificial stress is really in the sum
    plain = _reference_accelerations(p, sim.srho2, 0.0 * sim.rstress, sim.has_r, sim.csound,
                                     num.alpha, num.beta, num.artificial_stress_exponent)
    assert np.abs(plain - ref).max() > 1e-3 * scale
