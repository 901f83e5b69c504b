"""The reduced Winkler specimen: column law from the material library, path dependence,
couplings, parameter validation, and the linear stand-in."""
import math

import numpy as np
import pytest

from solver.fixtures import FixtureCoupling
from solver.factory import winkler as build
from solver.linear import LinearFoam
from solver.materials import foam_pair
from solver.materials.single_element import drive
from solver.specimen import Specimen, SpecimenError
from solver.winkler import load_params

H = 0.0224


def fc(**ov):
    return build("CF-Issa", FixtureCoupling("fc"), load_params(overrides=ov or None))


def pose(z=0.0, ry=0.0):
    p = np.zeros(6)
    p[2], p[4] = z, ry
    return p


def test_elastic_axial_stiffness_is_sum_of_confined_columns():
    """Small uniform compression: Kzz = sum(M_i A_i) / H (true strain d/H for d << H)."""
    sp = fc()
    sp.respond(pose(-2e-6))
    weak, strong = foam_pair("CF-Issa")
    area = sp.foam.cols[:, 2]
    M = np.where(sp.foam.cols[:, 3] == 0, weak.p_wave_modulus_pa, strong.p_wave_modulus_pa)
    assert sp.tangent()[2, 2] == pytest.approx(np.sum(M * area) / H, rel=2e-3)


def test_crushed_force_follows_library_confined_curves():
    """Uniform 3 mm compression (no tilt): Fz = sum A_i sigma_confined(eps) of each half,
    with the confined curves from single_element.drive."""
    sp = fc()
    d = 3e-3
    for z in np.linspace(0, -d, 31)[1:]:
        w = sp.respond(pose(z))
    eps = math.log(H / (H - d))
    sig = [np.interp(eps, r.strain, r.stress_pa)
           for r in (drive(m, "confined", 0.3, 600) for m in foam_pair("CF-Issa"))]
    area = sp.foam.cols[:, 2]
    expect = sum(area[sp.foam.cols[:, 3] == k].sum() * sig[k] for k in (0, 1))
    assert w[2] == pytest.approx(expect, rel=5e-3)
    assert sig[0] < sig[1]       # 20 PCF weaker than 30 PCF at the same strain


def test_crushing_is_path_dependent_and_reloads_elastically():
    sp = fc()
    for z in np.linspace(0, -3e-3, 31)[1:]:
        f_loaded = sp.respond(pose(z))[2]
    weak, strong = foam_pair("CF-Issa")
    M = np.where(sp.foam.cols[:, 3] == 0, weak.p_wave_modulus_pa, strong.p_wave_modulus_pa)
    # unloading follows the confined modulus on the true strain ln(H / (H - d))
    k_el = np.sum(M * sp.foam.cols[:, 2]) / (H - 3e-3)
    f_back = sp.respond(pose(-2.99e-3))[2]
    assert (f_loaded - f_back) / 1e-5 == pytest.approx(k_el, rel=0.01)
    assert sp.respond(pose(-2e-3))[2] == 0.0          # crushed foam stays crushed: lift-off
    assert sp.respond(pose(-3e-3))[2] == pytest.approx(f_loaded, rel=1e-6)


def test_tilting_into_the_weak_half_meets_less_resistance():
    """Same tilt magnitude: the moment resisting a tilt into the 20 PCF side is smaller
    once crushing starts (sign convention: ry < 0 lowers the x < 0 = weak side)."""
    out = []
    for s in (-1.0, 1.0):
        sp = fc()
        for z in np.linspace(0, -1.5e-3, 16)[1:]:
            sp.respond(pose(z))
        out.append(abs(sp.respond(pose(-1.5e-3, s * 0.02))[4]))
    assert out[0] < 0.9 * out[1]


def test_pasternak_layer_is_a_rotational_stiffness_g_t_a():
    """The Pasternak part of the FE stiffness is G_mean * t * A (N.m/rad) while elastic."""
    on, off = fc(), fc(coupling={"pasternak_depth_mm": 0.0})
    for sp in (on, off):
        sp.respond(pose(-2e-5))
    weak, strong = foam_pair("CF-Issa")
    g = 0.5 * (weak.shear_modulus_pa + strong.shear_modulus_pa)
    expect = g * 0.004 * 0.016 * 0.012
    assert on.tangent()[4, 4] - off.tangent()[4, 4] == pytest.approx(expect, rel=1e-3)


def test_bad_winkler_parameters_are_named():
    with pytest.raises(SpecimenError, match="coupling.spreading_width_mm"):
        load_params(overrides={"coupling": {"spreading_width_mm": 10.0}})
    with pytest.raises(SpecimenError, match="geometry.weak_side"):
        load_params(overrides={"geometry": {"weak_side": "left"}})
    with pytest.raises(SpecimenError, match="grid.columns_across"):
        load_params(overrides={"grid": {"columns_across": 7}})
    with pytest.raises(SpecimenError, match="section"):
        load_params(overrides={"bogus": {}})
    with pytest.raises(SpecimenError, match="pose"):
        fc().respond([0.0, 0.0, float("nan"), 0.0, 0.0, 0.0])


def test_linear_specimen_is_minus_k_times_pose():
    K = np.diag([1e6, 2e6, 3e6, 10.0, 20.0, 30.0])
    K[2, 4] = K[4, 2] = 100.0
    sp = Specimen(LinearFoam(K))
    p = np.array([1e-4, 0.0, -2e-4, 0.0, 0.01, 0.0])
    assert sp.respond(p) == pytest.approx(-K @ p)
    assert sp.tangent() == pytest.approx(K, rel=1e-6)
    with pytest.raises(SpecimenError, match="stiffness"):
        LinearFoam(np.triu(K) + np.eye(6))
