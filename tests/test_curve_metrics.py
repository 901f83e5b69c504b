"""R^2, RMSE and the CORA-style ratings on curves with known shifts and scalings."""
import numpy as np
import pytest

from protocols.curve_metrics import CoraParameters, corridor_rating, r_squared, rmse, score

T = np.linspace(0.0, 1.0, 1001)


def test_identical_curves_score_one():
    s = score(T ** 2, T ** 2)
    assert (s.r2, s.rmse, s.corridor, s.phase, s.size, s.shape, s.cora) == (1, 0, 1, 1, 1, 1, 1)


def test_a_scaled_ramp_by_hand():
    s = score(1.2 * T, T)
    # y = 1.2 t against t: the error 0.2 t; R^2 = 1 - (0.04/3) / (1/12) = 0.84,
    # RMSE = 0.2 / sqrt(3)
    assert s.r2 == pytest.approx(0.84, abs=2e-3) and s.rmse == pytest.approx(0.2 / np.sqrt(3), rel=2e-3)
    # corridor (inner 0.05, outer 0.5, kz 2): inside for t <= 0.25, then
    # ((0.5 - 0.2 t) / 0.45)^2: 0.25 + (5 / 0.2025) (0.45^3 - 0.3^3) / 3 = 0.77778
    assert s.corridor == pytest.approx(0.25 + 5.0 / 0.2025 * (0.45 ** 3 - 0.3 ** 3) / 3.0, abs=1e-3)
    # proportional: no shift, shape 1, size = (1 / 1.44)^1
    assert s.shift_fraction == 0.0 and s.phase == 1.0 and s.shape == pytest.approx(1.0)
    assert s.size == pytest.approx(1.0 / 1.44, rel=1e-9)
    assert s.cora == pytest.approx(0.5 * s.corridor + 0.5 * (0.25 + 0.25 / 1.44 + 0.5), rel=1e-9)


@pytest.mark.parametrize("delay", [0.005, 0.05, 0.08, 0.2])
def test_a_shifted_pulse_gives_the_phase_rating_of_its_shift(delay):
    pulse = lambda t: np.exp(-((t - 0.5) / 0.08) ** 2)     # noqa: E731
    s = score(pulse(T - delay), pulse(T))
    p = CoraParameters()
    if delay <= p.d_max:
        assert s.shift_fraction == pytest.approx(delay, abs=1.5e-3)
        expected = 1.0 if delay <= p.d_min else (p.d_max - delay) / (p.d_max - p.d_min)
        assert s.phase == pytest.approx(expected, abs=0.02)
        assert s.shape == pytest.approx(1.0, abs=1e-6) and s.size == pytest.approx(1.0, abs=1e-4)
    else:                                                 # beyond the search: phase 0
        assert s.phase == 0.0 and abs(s.shift_fraction) == pytest.approx(p.d_max, abs=1e-3)
    assert s.r2 < 1.0 if delay > 0.005 else s.r2 > 0.99


def test_offset_rmse_and_an_anti_correlated_shape():
    assert rmse(T + 0.1, T) == pytest.approx(0.1) and r_squared(T + 0.1, T) == pytest.approx(0.88, abs=1e-3)
    # outside the outer corridor everywhere: 0
    assert corridor_rating(T + 1.0, T) == 0.0
    s = score(np.sin(2 * np.pi * T), -np.sin(2 * np.pi * T))
    assert s.shape < 0.3 and s.corridor < 0.3
    with pytest.raises(ValueError, match="same length"):
        score(T, T[:-1])
