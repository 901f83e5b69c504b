"""The record filter's closed-form Butterworth design (rig/butterworth.py) against
scipy.signal.butter / sosfilt_zi, and against the Butterworth response itself."""
import numpy as np
import pytest
from scipy import signal

from rig.butterworth import butter_lowpass_sos, sos_steady_state

ORDERS = range(1, 9)          # rig.toml [acquisition] filter_order allows 1-8
#: cut-off over sampling rate: the rig's 50 Hz at 1 kHz, fs / 4 (K = 1, the real pole
#: at the origin), and a grid up to just below Nyquist
RATIOS = sorted({0.05, 0.25, *np.geomspace(0.01, 0.49, 15).round(6)})
#: cut-offs far below the tick rate (--tick-ms 0.01 with a 50 Hz filter: 5e-4)
LOW_RATIOS = np.geomspace(1e-5, 0.01, 7)


def _rel(got, ref):
    """Largest difference, relative to each section's largest entry."""
    return np.max(np.abs(got - ref) / np.max(np.abs(ref), axis=1, keepdims=True))


@pytest.mark.parametrize("order", ORDERS)
def test_sections_equal_scipy_butter_to_1e12(order):
    for fs in (100.0, 1000.0, 1e5):
        for r in list(RATIOS) + list(LOW_RATIOS):
            ref = signal.butter(order, r * fs, fs=fs, output="sos")
            got = butter_lowpass_sos(order, r * fs, fs)
            assert got.shape == ref.shape
            assert _rel(got, ref) < 1e-12, (order, r, fs)


@pytest.mark.parametrize("order", ORDERS)
def test_steady_state_equals_scipy_sosfilt_zi(order):
    for r in RATIOS:
        sos = signal.butter(order, r * 1000.0, fs=1000.0, output="sos")
        assert _rel(sos_steady_state(sos), signal.sosfilt_zi(sos)) < 1e-12, (order, r)
    # far below the tick rate the 2 x 2 steady-state system is ill-conditioned
    # (1 + a1 + a2 ~ 4 K^2 ~ (2 pi fc / fs)^2): scipy's LU solve and the closed form
    # both lose about log10(fs / fc)^2 digits, so they agree to ~1e-16 (fs / fc)^2
    for r in LOW_RATIOS:
        sos = signal.butter(order, r * 1000.0, fs=1000.0, output="sos")
        tol = max(1e-12, 1e-15 / r ** 2)
        assert _rel(sos_steady_state(sos), signal.sosfilt_zi(sos)) < tol, (order, r)


@pytest.mark.parametrize("order", ORDERS)
def test_response_is_butterworth(order):
    """Unit gain at DC, 1/sqrt(2) at the cut-off, |H|^2 = 1 / (1 + (tan(pi f / fs) /
    tan(pi fc / fs))^(2N)) (the prewarped Butterworth magnitude) at other frequencies."""
    fs, fc = 1000.0, 50.0
    sos = butter_lowpass_sos(order, fc, fs)
    f = np.array([1e-9, 10.0, fc, 120.0, 400.0])
    _, h = signal.sosfreqz(sos, worN=f, fs=fs)
    ratio = np.tan(np.pi * f / fs) / np.tan(np.pi * fc / fs)
    assert np.abs(h) == pytest.approx(1.0 / np.sqrt(1.0 + ratio ** (2 * order)), rel=1e-9)


@pytest.mark.parametrize("order", [1, 2, 5])
def test_steady_state_starts_a_step_at_rest(order):
    """From sos_steady_state the filter's output to a constant input is that constant
    from the first sample on (no start-up transient: what Acquisition.reset needs)."""
    sos = butter_lowpass_sos(order, 50.0, 1000.0)
    y, _ = signal.sosfilt(sos, np.full(50, 3.0), zi=3.0 * sos_steady_state(sos))
    assert y == pytest.approx(np.full(50, 3.0), rel=1e-12)
