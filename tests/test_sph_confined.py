"""Foam block in a frictionless rigid box vs the single-element confined curve.

A 6^3 CF-Issa-20 block sits in five frictionless walls; a sixth (top) wall moves
down at 0.2 % of the P-wave speed with light damping (0.2 of critical for the
fundamental mode), a quasi-static rate: the dynamic over-stress rho c v is
~0.6 % of the plateau stress. Stress = top-wall force / area, strain = log of the
height ratio (the material library's strain measure). The issue's tolerance is
5 % up to 30 % strain; measured <= 2.4 % (from 5 % strain; at 2 % the elastic
ramp lies within 3 %).
"""
import numpy as np
import pytest

from solver.materials import preset
from solver.materials.single_element import drive
from solver.sph import Simulation, Wall, block
from solver.sph.numerics import Numerics

#: The forms checked here: the default and the energy-consistent one (one density, so
#: the volume form is the mass form).
MOMENTUM_FORMS_TESTED = ("mass", "consistent")


TARGETS = (0.02, 0.05, 0.10, 0.15, 0.20, 0.25, 0.30)


def confined_errors(numerics=None):
    """(relative stress errors at TARGETS' strains, final KE / IE) of the 6^3 block
    under `numerics` (solver defaults if None)."""
    mat = preset("CF-Issa-20")
    size = 8e-3
    m = block((size,) * 3, 6, [mat], walls="five", friction=0.0)
    c = mat.p_wave_speed_m_s()
    top = Wall(m.hi, (0, 0, -1), 0.0, velocity=(0, 0, -0.002 * c), name="top")
    damping = 0.2 * np.pi * c / (2.0 * size)
    sim = Simulation(m.particles, m.table, walls=m.walls + [top], domain=m.domain,
                     damping_per_s=damping, numerics=numerics)
    ref = drive(mat, "confined", 0.32, 320)
    targets = TARGETS
    errors = []
    k = 0
    while k < len(targets):
        sim.step()
        strain = -np.log(1.0 - (m.hi[2] - top.point[2]) / size)
        if strain >= targets[k]:
            stress = sim.wall_force[-1, 2] / size ** 2
            errors.append(stress / np.interp(strain, ref.strain, ref.stress_pa) - 1.0)
            k += 1
    return errors, sim.ke_ratio()


@pytest.mark.slow
@pytest.mark.parametrize("form", MOMENTUM_FORMS_TESTED)
def test_confined_compression_matches_single_element(form):
    errors, ke_ratio = confined_errors(Numerics.from_defaults(momentum_form=form))
    assert max(abs(e) for e in errors) < 0.05, errors
    assert ke_ratio < 1e-3
