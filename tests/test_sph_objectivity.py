"""A pre-stressed block under rigid rotation keeps its stress magnitude (objectivity).

Every particle follows x(t) = R(omega t) x0 with v = omega x x; the solver's
stress path (velocity gradient, Hughes-Winget rotation, material update) runs
each step. Rigid motion has D = 0 exactly with the corrected gradient, and the
Hughes-Winget rotation is orthogonal, so the von Mises stress may change only by
round-off (1e-9); after a quarter turn about z the uniaxial stress sigma_xx = S
must have become sigma_yy = S (tolerance 1e-3 of S: the rotation angle of the
discrete update differs from omega t by O((omega dt)^3) per step). A stress
update without the Jaumann rotation would leave sigma_xx = S and fail.
"""
import numpy as np

from solver.materials import LinearElastic
from solver.materials.kernels import pressure_and_mises
from solver.sph import Simulation, block


def test_rigid_rotation_keeps_stress_magnitude():
    mat = LinearElastic(name="elastic", youngs_modulus_pa=100e6, poisson_ratio=0.3,
                        density_kg_m3=1000.0)
    m = block((4e-3,) * 3, 6, [mat], walls="none")
    s0 = -2.0e6
    m.particles.sig[:, 0] = s0
    sim = Simulation(m.particles, m.table, domain=m.domain)
    x0 = sim.p.x.copy()
    centre = x0.mean(axis=0)
    omega = 50.0  # rad/s
    steps = 400
    dt = 0.5 * np.pi / omega / steps
    q0 = pressure_and_mises(sim.p.sig[0])[1]
    for k in range(steps):
        th = omega * (k + 0.5) * dt  # mid-step configuration
        c, s = np.cos(th), np.sin(th)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        sim.p.x[:] = centre + (x0 - centre) @ rot.T
        rel = sim.p.x - centre
        sim.p.v[:] = omega * np.stack([-rel[:, 1], rel[:, 0], np.zeros(len(rel))], axis=1)
        sim.update_stress(dt)
    q = np.array([pressure_and_mises(s)[1] for s in sim.p.sig])
    assert np.abs(q / q0 - 1.0).max() < 1e-9
    assert np.abs(sim.p.sig[:, 1] / s0 - 1.0).max() < 1e-3
    assert np.abs(sim.p.sig[:, 0] / s0).max() < 1e-3
