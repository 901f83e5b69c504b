"""Elastic flat-punch stiffness vs the half-space solution K = 2 a E / (1 - nu^2).

Quarter model: the punch axis lies on the intersection of two frictionless
walls, whose mirror ghosts are exact symmetry planes, so a 10 x 10 x 10 mm
quarter block stands for a 20 x 20 x 10 mm block, 8 punch radii wide and 4 deep
on a frictionless base. The frictionless rigid punch (radius a = L/4) is pushed
to 1 % of a and held; K = 4 F / depth. The finite block is somewhat stiffer than
a half-space and the discrete contact edge softer; the issue's tolerance is 15 %.
Measured: 2.4 % at 3 particles per punch radius, 1.4 % at 4 (converging).
"""
import numpy as np
import pytest

from solver.materials import LinearElastic
from solver.sph import Simulation, Wall, block, flat_punch
from solver.sph.numerics import Numerics
from solver.sph.particles import Particles

MAT = LinearElastic(name="elastic", youngs_modulus_pa=100e6, poisson_ratio=0.3,
                    density_kg_m3=1000.0)


def punch_stiffness(n: int, numerics=None) -> float:
    """Full-model punch stiffness (N/m) from a quarter model with n particles per edge,
    under `numerics` (solver defaults if None)."""
    edge = 10e-3
    dx = edge / n
    a = edge / 4.0
    full = block((2 * edge, 2 * edge, edge), 2 * n, [MAT], walls="none")
    x = full.particles.x
    x = x[(x[:, 0] > 0) & (x[:, 1] > 0)]
    parts = Particles.create(x, dx, np.zeros(len(x), dtype=np.int64),
                             np.full(len(x), MAT.density_kg_m3), 1.3)
    lo, hi = np.array([0.0, 0.0, -edge]), np.array([edge, edge, 0.0])
    walls = [Wall(lo, (1, 0, 0), 0.0), Wall(lo, (0, 1, 0), 0.0), Wall(lo, (0, 0, 1), 0.0)]
    c = MAT.p_wave_speed_m_s()
    speed = 0.002 * c
    depth_max = 0.01 * a
    ramp = depth_max / speed

    def path(t):
        return np.array([0.0, 0.0, -min(speed * t, depth_max)]), np.eye(3)

    punch = flat_punch((0, 0, 0), diameter=2 * a, friction=0.0, path=path)
    sim = Simulation(parts, full.table, walls=walls, bodies=[punch], domain=(lo, hi),
                     damping_per_s=0.5 * np.pi * c / (2 * edge), numerics=numerics)
    forces = []
    while sim.t < 8.0 * ramp:
        sim.step()
        if sim.t > 7.0 * ramp:
            forces.append(punch.force[2])
    return 4.0 * float(np.mean(forces)) / depth_max


def punch_errors(numerics=None, resolutions=(12, 16)) -> list[float]:
    """Relative stiffness errors against the half-space at each resolution."""
    a = 2.5e-3
    k_ref = 2.0 * a * MAT.youngs_modulus_pa / (1.0 - MAT.poisson_ratio ** 2)
    return [punch_stiffness(n, numerics) / k_ref - 1.0 for n in resolutions]


@pytest.mark.slow
@pytest.mark.parametrize("form", ("mass", "consistent"))
def test_flat_punch_stiffness_and_convergence(form):
    err = punch_errors(Numerics.from_defaults(momentum_form=form))
    assert all(abs(e) < 0.15 for e in err), err
    assert abs(err[1]) < abs(err[0]), err
