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
