"""Elastic P-wave arrival in a laterally confined bar (uniaxial strain).

A piston wall starts moving at v0 into a bar whose four sides are frictionless
walls, so the front travels at the P-wave speed c = sqrt((K + 4G/3) / rho). The
arrival time at a station is when the station's mean axial velocity passes v0/2;
the speed is taken between two stations 24 spacings apart, which removes the
start-up of the piston contact. Tolerance 5 % (the issue's); measured ~2.3 % at
48 x 6 x 6 particles (SPH dispersion smears the front over a few spacings).
"""
import numpy as np

from solver.materials import LinearElastic
from solver.sph import Simulation, Wall, block


def test_p_wave_speed_within_5_percent():
    mat = LinearElastic(name="elastic", youngs_modulus_pa=200e6, poisson_ratio=0.3,
                        density_kg_m3=1000.0)
    n, width = 48, 6
    length = 48e-3
    dx = length / n
    m = block((length, width * dx, width * dx), n, [mat], walls="none")
    lo, hi = m.lo, m.hi
    v0 = 1.0
    walls = [Wall(lo, (0, 0, 1), 0.0), Wall(hi, (0, 0, -1), 0.0), Wall(lo, (0, 1, 0), 0.0),
             Wall(hi, (0, -1, 0), 0.0), Wall(lo, (1, 0, 0), 0.0, velocity=(v0, 0, 0))]
    sim = Simulation(m.particles, m.table, walls=walls, domain=m.domain)
    x0 = sim.p.in_original_order("x")[:, 0]
    stations = [lo[0] + (i + 0.5) * dx for i in (n // 4, 3 * n // 4)]
    masks = [np.abs(x0 - s) < 0.5 * dx for s in stations]
    c = mat.p_wave_speed_m_s()
    arrival = [None, None]
    while arrival[1] is None and sim.t < 2.0 * (stations[1] - lo[0]) / c:
        sim.step()
        vx = sim.p.in_original_order("v")[:, 0]
        for k, mask in enumerate(masks):
            if arrival[k] is None and vx[mask].mean() > 0.5 * v0:
                arrival[k] = sim.t
    assert arrival[0] is not None and arrival[1] is not None
    speed = (stations[1] - stations[0]) / (arrival[1] - arrival[0])
    assert abs(speed / c - 1.0) < 0.05, speed / c
