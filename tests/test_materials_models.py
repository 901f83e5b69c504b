"""Crushable foam, elastic and plastic-kinematic models against closed forms."""
import math

import numpy as np
import pytest

from solver.materials import CrushableFoam, MaterialTable, foam_curve, preset, preset_names
from solver.materials.fit import check
from solver.materials.kernels import yield_function
from solver.materials.layout import S_EBAR, ST_ELASTIC, ST_FAILED
from solver.materials.single_element import drive

FOAMS = [n for n in preset_names() if isinstance(preset(n), CrushableFoam)]


@pytest.mark.parametrize("name", preset_names())
def test_single_element_reproduces_input_curve(name):
    # The study's acceptance criterion for every material (thesis section 4.3).
    r2, rmse, eps, sig, _ = check(preset(name))
    assert r2 >= 0.9999
    assert rmse <= 1e-6 * sig.max()  # exact up to round-off, far inside the criterion


@pytest.mark.parametrize("name", FOAMS)
def test_hydrostatic_first_yield_is_sigma_c_over_k(name):
    m = preset(name)
    res = drive(m, "hydrostatic", 0.2, 200)
    assert res.first_yield_pa == pytest.approx(m.hardening.yield_pa / m.k, rel=1e-9)


@pytest.mark.parametrize("name", FOAMS)
def test_uniaxial_first_yield_is_sigma_c(name):
    m = preset(name)
    assert drive(m, "uniaxial", 0.2, 100).first_yield_pa == pytest.approx(m.hardening.yield_pa,
                                                                           rel=1e-9)


@pytest.mark.parametrize("name", ["CF-Issa-20", "CF-Schulze-30", "SB-CF-102"])
def test_confined_and_shear_first_yield_closed_forms(name):
    m = preset(name)
    K, G, a, sc = m.bulk_modulus_pa, m.shear_modulus_pa, m.alpha, m.hardening.yield_pa
    c = math.sqrt(1 + a * a / 9)
    # Uniaxial strain: p = K e, q = 2 G e, sigma_zz = (K + 4G/3) e.
    e_y = c * sc / math.sqrt((2 * G) ** 2 + (a * K) ** 2)
    assert drive(m, "confined", 0.2, 200).first_yield_pa == pytest.approx(
        (K + 4 * G / 3) * e_y, rel=1e-9)
    # Simple shear: p = 0, q = sqrt(3) tau.
    assert drive(m, "shear", 0.2, 200).first_yield_pa == pytest.approx(c * sc / math.sqrt(3),
                                                                       rel=1e-9)


@pytest.mark.parametrize("nu_p", [None, 0.339, 0.1, 0.0, 0.45])
def test_plastic_poisson_ratio_from_uniaxial_run(nu_p):
    base = preset("CF-Issa-20")
    m = CrushableFoam(name="t", youngs_modulus_pa=base.youngs_modulus_pa,
                      poisson_ratio=base.poisson_ratio, density_kg_m3=320.0, k=base.k,
                      hardening=base.hardening, plastic_poisson_ratio=nu_p)
    res = drive(m, "uniaxial", 0.3, 150)
    ep = res.plastic_strain_tensor[-1]
    # default: associated flow, nu_p = (3 - k^2) / 6 = (3 - 0.933^2) / 6 = 0.3549185
    assert base.k == 0.933
    expected = 0.3549185 if nu_p is None else nu_p
    assert -ep[0] / ep[2] == pytest.approx(expected, abs=1e-9)
    assert -ep[1] / ep[2] == pytest.approx(expected, abs=1e-9)
    # Work-conjugate equivalent strain equals the axial plastic strain in uniaxial compression.
    assert res.plastic_strain[-1] == pytest.approx(-ep[2], rel=1e-9)


@pytest.mark.parametrize("name", FOAMS)
def test_plastic_step_ends_on_surface(name):
    m = preset(name)
    t = MaterialTable.of(m)
    rng = np.random.default_rng(7)
    sig = np.zeros((200, 6))
    st = t.new_state(200)
    for _ in range(5):
        deps = rng.normal(0, 0.02, (200, 6)) - np.array([0.01, 0.01, 0.01, 0, 0, 0])
        sig, status = t.update(np.zeros(200), sig, deps, st)
    plastic = status == 1
    assert plastic.sum() > 100
    for i in np.flatnonzero(plastic):
        f = yield_function(t.kinds[0], t.par[0], t.ceps[0], t.csig[0], t.cn[0], sig[i], st[i])
        sc = m.hardening.stress_at(st[i, S_EBAR])
        assert abs(f) <= 1e-8 * math.sqrt(1 + m.alpha ** 2 / 9) * sc


def test_table_update_matches_single_points():
    mats = (preset("CF-Issa-20"), preset("marrow"), preset("SB-MPK"))
    t = MaterialTable.of(*mats)
    rng = np.random.default_rng(3)
    ids = rng.integers(0, 3, 64)
    deps = rng.normal(0, 0.01, (64, 6))
    st = t.new_state(64)
    out, _ = t.update(ids, np.zeros((64, 6)), deps, st)
    for m in range(3):
        sel = ids == m
        t1 = MaterialTable.of(mats[m])
        s1 = t1.new_state(int(sel.sum()))
        o1, _ = t1.update(np.zeros(sel.sum()), np.zeros((sel.sum(), 6)), deps[sel], s1)
        np.testing.assert_allclose(out[sel], o1, rtol=1e-14, atol=1e-6)


def test_elastic_marrow_is_hookean():
    m = preset("marrow")
    res = drive(m, "uniaxial", 0.05, 10)
    assert res.stress_pa[-1] == pytest.approx(m.youngs_modulus_pa * 0.05, rel=1e-9)
    assert res.first_yield_pa is None
    lateral = res.strain_tensor[-1, 0] / res.strain_tensor[-1, 2]
    assert -lateral == pytest.approx(m.poisson_ratio, rel=1e-9)


def test_plastic_kinematic_bilinear_and_failure():
    m = preset("SB-MPK")
    res = drive(m, "uniaxial", 0.2, 400)
    eps = res.strain
    E, Et, sy = m.youngs_modulus_pa, m.tangent_modulus_pa, m.yield_pa
    before = res.plastic_strain < m.failure_strain
    # Bilinear curve: sigma = sy + Et (eps - sy/E) beyond yield, up to failure.
    pl = before & (eps > 1.5 * sy / E)
    # rtol: the mixed-control Newton stops at 1e-11 E of lateral stress.
    np.testing.assert_allclose(res.stress_pa[pl], sy + Et * (eps[pl] - sy / E), rtol=1e-8)
    # After the failure strain the point carries no stress.
    assert (~before).any()
    assert np.all(res.stress_pa[~before] == 0.0)
    t = MaterialTable.of(m)
    st = t.new_state(1)
    st[0, 1] = 1.0
    out, status = t.update([0], np.zeros((1, 6)), np.full((1, 6), 0.01), st)
    assert status[0] == ST_FAILED and not out.any()


def test_kinematic_bauschinger_shift():
    # Linear kinematic hardening: reverse yield after a prestrain comes at sy - (sigma - sy)
    # below zero, i.e. the elastic range stays 2 sy wide.
    m = preset("SB-MPK")
    t = MaterialTable.of(m)
    st = t.new_state(1)
    sig = np.zeros((1, 6))
    E = m.youngs_modulus_pa
    hist = np.concatenate([np.linspace(0, -0.03, 300), np.linspace(-0.03, 0.0, 300)[1:]])
    peak = None
    from solver.materials.single_element import UNIAXIAL_STRESS_FREE, drive_strain_path
    h = np.zeros((hist.size, 6))
    h[:, 2] = hist
    res = drive_strain_path(m, h, UNIAXIAL_STRESS_FREE)
    peak = res.stress_pa[299]
    dsig = np.diff(res.stress_pa[299:])
    deps = np.diff(res.strain[299:])
    elastic = np.isclose(dsig / deps, E, rtol=1e-6)
    # The unloading stays elastic until the stress has changed by 2 sy.
    first_plastic = np.argmin(elastic)
    assert res.stress_pa[299 + first_plastic] == pytest.approx(peak - 2 * m.yield_pa,
                                                                abs=E * 1e-4)
    assert sig is not None and st is not None


def test_tension_cutoff_caps_mean_stress():
    base = preset("CF-Issa-20")
    m = CrushableFoam(name="t", youngs_modulus_pa=base.youngs_modulus_pa,
                      poisson_ratio=base.poisson_ratio, density_kg_m3=320.0, k=base.k,
                      hardening=base.hardening, tension_cutoff_pa=1e6)
    t = MaterialTable.of(m)
    st = t.new_state(1)
    out, _ = t.update([0], np.zeros((1, 6)), np.array([[0.01, 0.01, 0.01, 0, 0, 0]]), st)
    assert out[0, :3].mean() == pytest.approx(1e6, rel=1e-12)


def test_foam_curve_shape():
    # Gibson-Ashby densification strain 1 - 1.4 rho/rho_s: 0.627 (20 PCF), 0.44 (30 PCF).
    from solver.materials.hardening import gibson_ashby_densification_strain
    assert gibson_ashby_densification_strain(320.0) == pytest.approx(0.6267, abs=1e-4)
    assert gibson_ashby_densification_strain(480.0) == pytest.approx(0.44, abs=1e-4)
    c = foam_curve(8e6, 0.6267)
    ep_d = -math.log(1 - 0.6267)
    assert c.yield_pa == 8e6
    # Plateau: within 20 % of yield up to half the densification strain ...
    assert c.stress_at(0.5 * ep_d) <= 1.2 * 8e6
    # ... then steep: above 5x yield at 0.95 ep_D, and still rising past the table.
    assert c.stress_at(0.95 * ep_d) >= 5 * 8e6
    slope = (c.stress_pa[-1] - c.stress_pa[-2]) / (c.plastic_strain[-1] - c.plastic_strain[-2])
    x = c.plastic_strain[-1] + 0.1
    assert c.stress_at(x) == pytest.approx(c.stress_pa[-1] + 0.1 * slope, rel=1e-12)


def test_elastic_status_below_yield():
    t = MaterialTable.of(preset("CF-Issa-30"))
    st = t.new_state(1)
    out, status = t.update([0], np.zeros((1, 6)), np.array([[0, 0, -1e-3, 0, 0, 0]]), st)
    assert status[0] == ST_ELASTIC and st[0, S_EBAR] == 0.0


def test_hardening_beyond_the_table_follows_the_last_slope():
    """CF-Issa-30's built curve ends at plastic strain 0.562 (0.97 of its
    densification strain); crushed further (true strain 1.3, plastic 0.578), the
    compiled update follows the documented last-slope extrapolation of the curve,
    which here is far above the table's last stress (253 vs 139 MPa)."""
    m = preset("CF-Issa-30")
    res = drive(m, "uniaxial", 1.3, 650)
    ep = res.plastic_strain[-1]
    assert ep > m.hardening.plastic_strain[-1] + 0.01
    assert res.stress_pa[-1] == pytest.approx(float(m.hardening.stress_at(ep)), rel=1e-9)
    assert res.stress_pa[-1] > 1.5 * m.hardening.stress_pa[-1]
