"""Contact friction obeys |F_t| <= mu |F_n| and reaches mu |F_n| in full slip.

A flat punch wider than the block presses 1 % into its top (no edge touches, so
every contact normal is vertical and the body force splits into F_n = F_z and
F_t = (F_x, F_y)), then slides sideways at 1 m/s while the block is held by its
five walls. Coulomb's bound must hold at every step (to round-off); once every
contact slips, |F_t| / |F_n| must be mu within 5 % (the regularisation only
softens sticking; a friction law scaled by the wrong force would miss it).
"""
import numpy as np
import pytest

from solver.materials import LinearElastic
from solver.sph import Simulation, block, flat_punch

MU = 0.15


@pytest.mark.slow
def test_coulomb_bound_and_full_slip():
    mat = LinearElastic(name="elastic", youngs_modulus_pa=50e6, poisson_ratio=0.3,
                        density_kg_m3=1000.0)
    edge = 6e-3
    m = block((edge,) * 3, 6, [mat], walls="five")
    c = mat.p_wave_speed_m_s()
    press = 0.01 * edge
    t_press = press / (0.002 * c)
    slide_speed = 1.0

    def path(t):
        z = -min(t / t_press, 1.0) * press
        x = slide_speed * max(0.0, t - 2.0 * t_press)
        return np.array([x, 0.0, z]), np.eye(3)

    punch = flat_punch((0, 0, 0), diameter=4 * edge, friction=MU, path=path)
    sim = Simulation(m.particles, m.table, walls=m.walls, bodies=[punch], domain=m.domain,
                     damping_per_s=0.2 * np.pi * c / (2 * edge))
    ratios = []
    while sim.t < 3.0 * t_press:
        sim.step()
        fn = abs(punch.force[2])
        ft = float(np.hypot(punch.force[0], punch.force[1]))
        assert ft <= MU * fn * (1.0 + 1e-12) + 1e-12
        if sim.t > 2.5 * t_press:
            ratios.append(ft / fn)
    assert np.min(ratios) > 0.95 * MU
