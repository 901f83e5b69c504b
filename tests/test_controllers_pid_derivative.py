"""The PID's derivative and integral terms against python-control's model of the same
controller (every shipped gain has kd = 0, so only this test exercises D)."""
import control as ct
import numpy as np
import pytest

from controllers.gains import G_B, G_KAW, G_KD, G_KI, G_KP, G_OUT, G_RATE, G_TF, NGAIN
from controllers.pid import NPID, pid_step

DT = 1e-3


def pid_gains(kp, ki, kd, tf):
    g = np.zeros(NGAIN)
    g[[G_KP, G_KI, G_KD, G_TF, G_B, G_OUT, G_RATE, G_KAW]] = kp, ki, kd, tf, 1.0, 1e9, 1e12, 0.0
    return g


def measurement_step(g, n):
    """Outputs of pid_step for r = 0 and a unit step of the measurement at tick 0."""
    st = np.zeros(NPID)
    return np.array([pid_step(g, st, 0.0, 1.0, DT) for _ in range(n)])


def python_control_pid(kp, ki, kd, tf):
    """C(z) from e = -y to v: kp + ki/s by forward Euler (the integrator is updated
    after the output) + kd s / (tf s + 1) by backward differences (the filtered
    derivative on the measurement), as the module docstring states."""
    s = ct.tf("s")
    c = ct.sample_system(kd * s / (tf * s + 1), DT, method="backward_diff") + kp
    return c + ct.sample_system(ki / s, DT, method="euler") if ki else c


@pytest.mark.parametrize("kp, ki, kd, tf", [(0.0, 0.0, 0.01, 0.004),
                                            (0.5, 20.0, 0.01, 0.004),
                                            (2.0e-8, 6.0e-6, 1.0e-9, 0.002)])
def test_pid_with_derivative_matches_the_python_control_model(kp, ki, kd, tf):
    n = 60
    v = measurement_step(pid_gains(kp, ki, kd, tf), n)
    ref = ct.forced_response(python_control_pid(kp, ki, kd, tf), np.arange(n) * DT,
                             -np.ones(n)).outputs
    # python-control's polynomial arithmetic leaves ~5e-9 of the output scale at the
    # force-mode coefficients (1e-9..1e-5); a wrong term changes the output by O(scale)
    scale = kp + kd / (tf + DT) + ki * n * DT
    np.testing.assert_allclose(v, ref, rtol=0, atol=2e-8 * scale)


def test_derivative_kick_opposes_a_rising_measurement_and_decays_with_tf():
    """Closed form of the filtered derivative on the measurement: a unit step of y
    gives v_n = -kd / (tf + dt) (tf / (tf + dt))^n, i.e. it pushes against the rise
    (negative) and decays with time constant ~tf."""
    kd, tf = 0.01, 0.004
    v = measurement_step(pid_gains(0.0, 0.0, kd, tf), 20)
    n = np.arange(20)
    np.testing.assert_allclose(v, -kd / (tf + DT) * (tf / (tf + DT)) ** n, rtol=1e-12)
    assert v[0] == pytest.approx(-2.0)             # -0.01 / 0.005 by hand
