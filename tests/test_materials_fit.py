"""The automatic single-element fit recovers a known curve."""
import numpy as np
import pytest

from solver.materials import preset
from solver.materials.fit import fit_csv, uniaxial_response


def test_fit_recovers_known_curve(tmp_path):
    truth = preset("CF-Schulze-30")
    eps = np.linspace(0.002, 0.5, 160)
    sig = uniaxial_response(truth, eps)
    csv = tmp_path / "curve.csv"
    np.savetxt(csv, np.c_[eps, sig / 1e6], delimiter=",", header="strain,stress_mpa")
    res = fit_csv(csv, preset("CF-Issa-30"))   # starts from another foam's parameters
    assert res.r2 >= 0.9999
    assert res.material.youngs_modulus_pa == pytest.approx(truth.youngs_modulus_pa, rel=5e-3)
    ep = np.array([0.0, 0.1, 0.3, 0.45])
    np.testing.assert_allclose(res.material.hardening.stress_at(ep),
                               truth.hardening.stress_at(ep), rtol=1e-2)


def _lab_curve(E_mpa=150.0, yield_mpa=5.0, noise=0.01, toe=0.0, seed=1, n=200, step=0.0025):
    """A lab-shaped uniaxial curve of a known foam: first row (0, 0), `n` points at
    `step`, Gaussian noise of `noise` x yield, optionally a seating toe of length `toe`
    (C1 quadratic, after which the curve is the foam's shifted by toe / 2)."""
    from dataclasses import replace
    from solver.materials.hardening import foam_curve
    truth = replace(preset("CF-Issa-20"), youngs_modulus_pa=E_mpa * 1e6,
                    hardening=foam_curve(yield_mpa * 1e6, 0.6))
    eps = np.arange(1, n + 1) * step
    sig = uniaxial_response(truth, np.maximum(eps - toe / 2, 1e-9))
    if toe:
        sig = np.where(eps < toe, E_mpa * 1e6 * eps ** 2 / (2 * toe), sig)
    sig = sig + np.random.default_rng(seed).normal(0.0, noise * yield_mpa * 1e6, n)
    return np.r_[0.0, eps], np.r_[0.0, np.maximum(sig, 0.0)]


@pytest.mark.parametrize("noise", [0.005, 0.01, 0.02])
@pytest.mark.parametrize("toe", [0.0, 0.02])
def test_fit_holds_on_noisy_lab_shaped_curves(noise, toe):
    """The issue's case (E 150 MPa, yield 5 MPa, 1 % noise, 200 points at 0.0025) used
    to fit E = 301 MPa and a yield of 0.035 MPa. E back within 4 % (the slope of ~13
    noisy points below yield), the yield within 1.5 x the noise, the toe found (half
    its length)."""
    from solver.materials.fit import fit_uniaxial
    eps, sig = _lab_curve(noise=noise, toe=toe, seed=int(noise * 1000) + int(toe * 100))
    res = fit_uniaxial(eps, sig, preset("CF-Issa-20"))
    assert res.material.youngs_modulus_pa == pytest.approx(150e6, rel=0.04)
    # the yield rests on the ~5 points round the knee: 3 sigma of their mean is ~1.35 x
    # the noise (1 % floor for the knot discretisation)
    tol_yield = max(0.01, 1.5 * noise)
    assert res.material.hardening.yield_pa == pytest.approx(5e6, rel=tol_yield)
    assert res.features.modulus_pa == pytest.approx(150e6, rel=0.04)
    assert res.features.yield_pa == pytest.approx(5e6, rel=tol_yield)
    assert res.features.toe_strain == pytest.approx(toe / 2, abs=1.5e-3)
    # the plateau: 20 % plastic strain, within the noise
    np.testing.assert_allclose(res.material.hardening.stress_at(np.array([0.2])),
                               foam_stress_at_02(), rtol=0.02)


def foam_stress_at_02():
    from solver.materials.hardening import foam_curve
    return foam_curve(5e6, 0.6).stress_at(np.array([0.2]))


def test_a_curve_with_a_negative_row_is_refused_naming_the_row():
    from solver.materials import MaterialError
    from solver.materials.fit import fit_uniaxial
    eps, sig = _lab_curve()
    sig[5] = -1.0
    with pytest.raises(MaterialError, match="row 6"):
        fit_uniaxial(eps, sig, preset("CF-Issa-20"))
