"""The per-particle artificial stress against numpy's eigen-decomposition.

Gray-Monaghan-Swift: a principal stress sigma_a above the tension floor gets
R_a = -eps sigma_a / rho^2 along its direction e_a, the others nothing. The
closed-form largest principal stress only gates the Jacobi decomposition, so it
must agree with LAPACK within its stated PRINCIPAL_RTOL of the stress scale also
where eigenvalues repeat (uniaxial, hydrostatic, zero), where the cubic's
trigonometric form loses half its digits; the artificial stress itself must match
the spectral reconstruction to 1e-9.
"""
import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from solver.sph.stress import PRINCIPAL_RTOL, artificial_stress, largest_principal

# components below 1 mPa are zero: their squares would be subnormal, and a stress
# that small is 1e-9 of any tension floor the solver uses
stress_pa = st.floats(-1e6, 1e6, allow_nan=False).map(lambda s: s if abs(s) >= 1e-3 else 0.0)


def _matrix(s):
    return np.array([[s[0], s[3], s[5]], [s[3], s[1], s[4]], [s[5], s[4], s[2]]])


@given(st.lists(stress_pa, min_size=6, max_size=6))
def test_largest_principal_matches_lapack(s):
    expect = np.linalg.eigvalsh(_matrix(s)).max()
    top, scale = largest_principal(*s)
    assert abs(top - expect) <= PRINCIPAL_RTOL * scale + 1e-300
    # |q| <= M and p <= sqrt(1.5) M for entries bounded by M: the tolerance stays tight
    assert scale <= 2.25 * max(abs(c) for c in s) + 1e-300


def test_largest_principal_repeated_roots():
    for s in ([0.0] * 6, [2e5, 2e5, 2e5, 0, 0, 0], [-3e5, -3e5, 1e5, 0, 0, 0],
              [1e5, -3e5, -3e5, 0, 0, 0]):
        top, scale = largest_principal(*s)
        assert abs(top - np.linalg.eigvalsh(_matrix(s)).max()) <= PRINCIPAL_RTOL * scale


@given(st.lists(stress_pa, min_size=6, max_size=6))
def test_artificial_stress_is_the_tensile_spectral_part(s):
    rho, eps, floor = 320.0, 0.3, 50.0
    out = np.empty(6)
    has = artificial_stress(np.array(s), rho, eps, floor, out, np.empty((3, 3)), np.empty(3),
                            np.empty((3, 3)))
    vals, vecs = np.linalg.eigh(_matrix(s))
    on = vals > floor
    expect = (vecs[:, on] * (-eps * vals[on] / rho ** 2)) @ vecs[:, on].T
    scale = eps * max(1.0, max(abs(c) for c in s)) / rho ** 2
    if np.any(np.abs(vals - floor) < 1e-6 * max(1.0, np.abs(vals).max())):
        return  # a principal stress on the floor itself: either side is right
    assert has == bool(on.any())
    got = _matrix(out)
    assert np.abs(got - expect).max() <= 1e-9 * scale
