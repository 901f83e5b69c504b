"""Loop analysis against loops derived by hand from the tick loop's difference equations."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from controllers.analysis import analyse_loop
from controllers.loop_model import AxisLoop, AxisPID, ServoModel

DT = 1e-3


def test_margins_of_the_deadbeat_integral_loop_match_the_closed_form():
    # wn = 1/dt, zeta = 0.5 makes the semi-implicit Euler drive x_{i+1} = u_i: G = 1/z.
    # With an integral controller L = g / (z (z - 1)), g = ki dt k; on z = e^{j theta}:
    # |L| = g / (2 sin(theta/2)), angle L = -pi/2 - 3 theta / 2. Hence the phase crossover
    # theta = pi/3 (1/(6 dt) Hz) with gain margin 1/g, the gain crossover
    # theta = 2 asin(g/2) with phase margin pi/2 - 3 asin(g/2).
    g, k = 0.2, 3.0e6
    loop = AxisLoop(AxisPID(0.0, g / (DT * k), 0.0, 0.002), ServoModel(1.0 / DT, 0.5, DT), k)
    m = analyse_loop(loop)
    assert m.gm_db == pytest.approx(20 * math.log10(1 / g), rel=1e-6)
    assert m.wpc_hz == pytest.approx(1.0 / (6 * DT), rel=1e-6)
    th = 2 * math.asin(g / 2)
    assert m.wgc_hz == pytest.approx(th / DT / (2 * math.pi), rel=1e-6)
    assert m.pm_deg == pytest.approx(math.degrees(math.pi / 2 - 3 * math.asin(g / 2)), rel=1e-6)
    # closed loop z^2 - z + g: real poles (1 +/- sqrt(1 - 4g))/2, so no overshoot
    assert m.stable and m.overshoot_pct == pytest.approx(0.0, abs=1e-9)


def hand_servo(z, wn, zeta):
    """x/u of w' = w + dt (wn^2 (u - x) - 2 zeta wn w), x' = x + dt w' (by hand):
    G = dt^2 wn^2 z / ((z - 1)(z - 1 + 2 zeta wn dt) + dt^2 wn^2 z)."""
    a = (wn * DT) ** 2
    return a * z / ((z - 1) * (z - 1 + 2 * zeta * wn * DT) + a * z)


def test_pi_loop_on_the_rig_drive_matches_the_hand_derived_response():
    wn, zeta, k = 2 * math.pi * 20.0, 0.7, 4.5e6
    kp, ki = 2e-8, 6e-6
    loop = AxisLoop(AxisPID(kp, ki, 0.0, 0.002), ServoModel(wn, zeta, DT), k)

    def L(w):
        z = np.exp(1j * w * DT)
        return (kp + ki * DT / (z - 1)) * k * hand_servo(z, wn, zeta)

    w = np.geomspace(0.1, 3000.0, 50)
    assert np.allclose(loop.frequency_response(w), L(w), rtol=1e-9)
    wgc = brentq(lambda w: abs(L(w)) - 1.0, 1.0, 300.0)
    wpc = brentq(lambda w: np.imag(L(w)), 50.0, 2000.0)
    m = analyse_loop(loop)
    assert m.wgc_hz == pytest.approx(wgc / (2 * math.pi), rel=1e-6)
    assert m.pm_deg == pytest.approx(180 + math.degrees(np.angle(L(wgc))), rel=1e-6)
    assert m.wpc_hz == pytest.approx(wpc / (2 * math.pi), rel=1e-6)
    assert m.gm_db == pytest.approx(-20 * math.log10(abs(L(wpc))), rel=1e-6)
    # the -3 dB bandwidth of y/r = (kp + I) k G / (1 + L) (b = 1) lies above the crossover
    assert m.bandwidth_hz > m.wgc_hz


def test_unstable_loop_has_no_step_figures():
    loop = AxisLoop(AxisPID(0.0, 1e-4, 0.0, 0.002), ServoModel(2 * math.pi * 20, 0.7, DT), 4.5e6)
    m = analyse_loop(loop)
    assert not m.stable and m.gm_db < 0.0 and math.isnan(m.overshoot_pct)
