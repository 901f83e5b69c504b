"""The Wendland C2 kernel: unit integral over its support and a gradient that is its
derivative (every SPH density, force and viscosity scales with both)."""
import math

import pytest
from scipy.integrate import quad

from solver.sph.kernel import dw_dr_over_r, dw_dr_over_r_inv, w

H = 1.3e-3


def test_kernel_integrates_to_one_over_its_support():
    total, _ = quad(lambda r: 4.0 * math.pi * r * r * w(r / H, H), 0.0, 2.0 * H, epsabs=0.0,
                    epsrel=1e-12)
    assert total == pytest.approx(1.0, rel=1e-10)
    assert w(2.0, H) == 0.0 and w(2.5, H) == 0.0


@pytest.mark.parametrize("q", [0.1, 0.7, 1.3, 1.9])
def test_gradient_is_the_derivative_of_the_kernel(q):
    r, dr = q * H, 1e-6 * H
    slope = (w((r + dr) / H, H) - w((r - dr) / H, H)) / (2.0 * dr)
    assert dw_dr_over_r(q, H) * r == pytest.approx(slope, rel=1e-7)
    assert dw_dr_over_r_inv(q, 1.0 / H) == pytest.approx(dw_dr_over_r(q, H), rel=1e-12)
