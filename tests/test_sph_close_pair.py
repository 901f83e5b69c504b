"""A compressed particle pair closer than the kernel's inflection point, and the
artificial stress of a crushed pair, against their closed forms.

Two particles on x, isotropic compression p (sigma = -p I) and no velocity: the
solver's pair acceleration is a_0 = m (sigma_0 / rho^2 + sigma_1 / rho^2) F r, so
|a_0| = 2 m p / rho^2 |dW/dr| with |dW/dr| = 5 sigma_k / h^4 q (1 - q/2)^3 for
q = r / h >= 1/2 and its peak value 5 sigma_k / h^4 (1/2) (3/4)^3 inside (Thomas &
Couchman 1992). With the kernel's own gradient the repulsion fell tenfold from
q = 1/2 to q = 0.02 (the compressive pairing that closed crushed foam particles to a
few hundredths of a spacing, benchmarks/indent_close_pair.py); now it never falls as
the pair closes.
"""
import math

import numpy as np
import pytest

from solver.sph import neighbours
from solver.sph.forces import accelerations, spacing
from solver.sph.kernel import Q_INFLECTION, dw_dr_over_r_inv, dw_dr_over_r_momentum

SIGMA_K = 21.0 / (16.0 * math.pi)          # Wendland C2, 3D
M, RHO, H, P = 2e-6, 300.0, 1.3e-3, 2e6    # kg, kg/m^3, m, Pa


def _pair(d, h=H, dx0=1e-3, sig=None, rstress=None):
    """Two particles d (m) apart on x, at rest, h (m), stress sigma (Voigt, Pa)."""
    x = np.array([[0.0, 0.0, 0.0], [d, 0.0, 0.0]])
    n = 2
    s = np.zeros((n, 6))
    s[:] = np.array([-P, -P, -P, 0, 0, 0]) if sig is None else sig
    order, nl = neighbours.build(x, h, 0.0)
    assert list(order) == [0, 1] and nl.index.size == 1
    r = np.zeros((n, 6)) if rstress is None else np.asarray(rstress, dtype=float)
    return dict(x=x, v=np.zeros((n, 3)), mass=np.full(n, M), rho=np.full(n, RHO),
                h=np.full(n, h), dx0=np.full(n, dx0), h0=np.full(n, H), srho2=s / RHO ** 2,
                csound=np.full(n, 500.0), rstress=r, has_r=np.full(n, rstress is not None),
                nl=nl)


def _acc(p, dp=None):
    acc = np.zeros((2, 3))
    accelerations(p["x"], p["v"], p["mass"], p["rho"], p["h"],
                  p["dx0"] if dp is None else dp, p["srho2"], p["rstress"], p["has_r"],
                  p["csound"], p["nl"], 1.0, 1.0, 4, acc)
    return acc


def test_compressed_pair_repulsion_holds_its_peak_inside_the_inflection_point():
    qs = np.concatenate([np.linspace(0.02, 0.48, 24), np.linspace(0.5, 1.98, 38)])
    got = []
    for q in qs:
        a = _acc(_pair(q * H))
        # pushed apart along x only, equal and opposite (momentum kept)
        assert a[0, 0] < 0.0 < a[1, 0]
        assert a[1, 0] == pytest.approx(-a[0, 0], rel=1e-12)
        assert np.abs(a[:, 1:]).max() < 1e-12 * abs(a[0, 0])
        slope = q * (1 - q / 2) ** 3 if q >= Q_INFLECTION else 0.5 * 0.75 ** 3
        expect = 2.0 * M * P / RHO ** 2 * 5.0 * SIGMA_K / H ** 4 * slope
        assert -a[0, 0] == pytest.approx(expect, rel=1e-12)
        got.append(-a[0, 0])
    # the repulsion never falls as the pair closes (no negative stiffness) ...
    assert np.all(np.diff(got) <= 1e-12 * max(got))
    # ... where the kernel's own gradient falls tenfold from q = 1/2 to 0.02
    own = [q * (1 - q / 2) ** 3 for q in (0.02, 0.5)]
    assert own[1] / own[0] > 10.0


def test_momentum_gradient_is_the_kernels_to_the_bit_outside_the_inflection_point():
    """Every pair at q >= 1/2 (all pairs of a lattice at h = 1.3 dx under any
    isotropic compression) gets exactly the kernel's gradient: runs without a pair
    that close are the runs of before, bit for bit."""
    inv_h = 1.0 / H
    for q in np.linspace(0.5, 2.5, 2001):
        assert dw_dr_over_r_momentum(q, inv_h) == dw_dr_over_r_inv(q, inv_h)
    assert dw_dr_over_r_momentum(0.1, inv_h) == pytest.approx(
        dw_dr_over_r_inv(0.5, inv_h) * 0.5 / 0.1, rel=1e-14)


def test_artificial_stress_of_a_crushed_pair_at_its_spacing_has_f_one():
    """A pair crushed to rho = 2.2 rho0 (h = h0 (1/2.2)^(1/3)), in tension along x with
    artificial stress R each, at its current spacing dx0 h / h0: the artificial part of
    the acceleration is m (R_0 + R_1) F r with f = W(r) / W(dp) = 1; the initial
    spacing would have given f^4 = 14 (the 14-fold repulsion that blew crushed
    clusters apart in the flat indentation at 8 per 10 mm)."""
    h = H * (1 / 2.2) ** (1 / 3)
    dx0 = H / 1.3
    dp = spacing(np.full(2, dx0), np.full(2, h), np.full(2, H))
    d = float(dp[0])
    r_xx = -0.3 * 1e5 / RHO ** 2                # -eps sigma_t / rho^2 (m^2 / s^2... / kg)
    tens = np.array([1e5, -P, -P, 0, 0, 0])
    with_r = _pair(d, h=h, dx0=dx0, sig=tens, rstress=[[r_xx, 0, 0, 0, 0, 0]] * 2)
    without = _pair(d, h=h, dx0=dx0, sig=tens)
    art = _acc(with_r, dp)[0, 0] - _acc(without, dp)[0, 0]
    q = d / h
    F = -5.0 * SIGMA_K / h ** 5 * (1 - q / 2) ** 3
    expect = M * 2 * r_xx * F * (-d)            # f = 1
    assert art == pytest.approx(expect, rel=1e-9)
    assert art < 0.0                             # repulsive: pushes particle 0 away (-x)
    old = _acc(with_r)[0, 0] - _acc(without)[0, 0]    # dp = dx0, the initial spacing
    assert old / art == pytest.approx(14.0, rel=0.05)
