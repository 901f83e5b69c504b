"""Position servo, encoder and load cell."""
import math

import numpy as np
import pytest

from rig.loadcell import GRAVITY_M_S2, arrays, auto_zero, read
from rig.noise import normals, stream
from rig.servo import (AX_AMAX, AX_ENC, AX_U, AX_V, AX_VMAX, AX_WN, AX_X, AX_ZETA, NAX,
                       encoder, servo_step)


#: a noise-free cell's generator state: none
QUIET = stream(0, False)


def axis(wn=2 * math.pi * 20, zeta=0.7, vmax=1.0, amax=1e3):
    ax = np.zeros((1, NAX))
    ax[0, [AX_WN, AX_ZETA, AX_VMAX, AX_AMAX, AX_ENC]] = wn, zeta, vmax, amax, 1e-7
    return ax


def step_response(ax, u, n, dt=1e-5):
    ax[0, AX_U] = u
    out = np.empty(n)
    for i in range(n):
        servo_step(ax, 0, dt)
        out[i] = ax[0, AX_X]
    return out


def test_second_order_overshoot_matches_damping():
    """zeta = 0.7: overshoot exp(-pi zeta / sqrt(1 - zeta^2)) = 4.6 %."""
    x = step_response(axis(), 1e-4, 20000)
    expect = math.exp(-math.pi * 0.7 / math.sqrt(1 - 0.49))
    assert x.max() / 1e-4 - 1 == pytest.approx(expect, abs=2e-3)
    assert x[-1] == pytest.approx(1e-4, rel=1e-3)


def test_velocity_limit_caps_a_large_step():
    ax = axis(vmax=0.01)
    step_response(ax, 0.01, 20000)
    x = step_response(ax, 0.05, 100000)
    assert np.max(np.abs(np.diff(x))) / 1e-5 <= 0.01 * (1 + 1e-9)
    assert abs(ax[0, AX_V]) <= 0.01


def test_encoder_quantises_to_its_resolution():
    ax = axis()
    ax[0, AX_X] = 1.234567e-4
    assert encoder(ax, 0) == pytest.approx(1.235e-4, abs=1e-12)


def test_auto_zero_noise_and_gravity_compensation():
    offset = np.array([3.0, -2.0, 6.0, 0.05, -0.04, 0.02])
    noise = np.array([0.15, 0.15, 0.3, 0.004, 0.004, 0.002])
    m, com = 0.5, (0.0, 0.0, 0.03)
    out, gw = np.zeros(6), np.zeros(6)
    for comp in (True, False):
        lcp, lcx, lcg = arrays(offset, noise, None, m, com, comp)
        auto_zero(lcp, lcx, lcg, np.zeros(6), np.zeros(6))
        read(lcp, lcx, lcg, np.zeros(6), np.zeros(6), QUIET, gw, out)
        assert out == pytest.approx(np.zeros(6), abs=1e-12)
        tilt = np.array([0.0, 0.0, 0.0, 0.0, 0.1, 0.0])
        read(lcp, lcx, lcg, np.zeros(6), tilt, QUIET, gw, out)
        # FE tilt 0.1 rad: the weight shows as Fx = m g ry unless compensated
        assert out[0] == pytest.approx(0.0 if comp else m * GRAVITY_M_S2 * 0.1, abs=1e-9)
    samples = np.empty((20000, 6))
    rng = stream(7, True)
    for i in range(len(samples)):
        read(lcp, lcx, lcg, np.zeros(6), np.zeros(6), rng, gw, out)
        samples[i] = out
    # 20000 samples: the sample sd scatters by 1 / sqrt(2 n) = 0.5 %; 3 % is 6 sigma
    assert samples.std(axis=0) == pytest.approx(noise, rel=0.03)


def test_the_noise_is_standard_normal_white_and_seeded():
    """rig/noise.py, the cell's noise model: standard normal draws (the cell scales
    them by noise_sd), uncorrelated from one reading to the next (a flat spectrum),
    the same stream from the same seed. n = 400 000 draws: the mean scatters by
    1 / sqrt(n) = 0.0016, the sd by 1 / sqrt(2 n) = 0.0011, a lag's correlation by
    0.0016; the bounds are 5 of those. The two-sided tail past 3 sd is 0.27 %, with a
    binomial scatter of 0.008 %; past 4 sd 6.3e-5 (25 draws): the ziggurat's tail
    method must give them (a ziggurat without it would give none past 3.44)."""
    from math import erfc, sqrt
    n = 400_000
    z = np.empty(n)
    normals(stream(20240611, True), n, z)
    again = np.empty(n)
    normals(stream(20240611, True), n, again)
    assert np.array_equal(z, again)
    other = np.empty(1000)
    normals(stream(20240612, True), 1000, other)
    assert not np.array_equal(z[:1000], other)
    assert abs(z.mean()) < 5 * 0.0016
    assert z.std() == pytest.approx(1.0, abs=5 * 0.0011)
    for lag in (1, 2, 3, 6, 7, 100):            # 6: the channel stride of the tick loop
        assert abs(np.corrcoef(z[:-lag], z[lag:])[0, 1]) < 5 * 0.0016
    p3 = erfc(3 / sqrt(2))
    assert (np.abs(z) > 3).mean() == pytest.approx(p3, abs=5 * sqrt(p3 / n))
    assert (np.abs(z) > 4).sum() >= 5
    # the distribution itself: the largest gap between the sample's and the normal's
    # cumulative distribution (Kolmogorov-Smirnov); 1.95 / sqrt(n) is its 0.1 % level
    from scipy.stats import norm
    zs = np.sort(z)
    cdf = norm.cdf(zs)
    gap = max(np.max(np.arange(1, n + 1) / n - cdf), np.max(cdf - np.arange(n) / n))
    assert gap < 1.95 / sqrt(n)
    # a power spectrum of the stream in 64 bands: flat within its scatter (white)
    seg = z[: (n // 1024) * 1024].reshape(-1, 1024)
    psd = (np.abs(np.fft.rfft(seg, axis=1)) ** 2).mean(axis=0)[1:-1] / 1024
    bands = psd[: 64 * (len(psd) // 64)].reshape(64, -1).mean(axis=1)
    # each band averages 390 segments x 8 bins of chi-square(2) / 2: scatter 1.8 %
    assert np.max(np.abs(bands - 1.0)) < 5 * 0.018
    assert stream(1, False).shape == (0,)


def test_crosstalk_matrix_mixes_the_channels():
    C = np.eye(6)
    C[0, 2] = 0.01                                     # 1 % of Fz leaks into Fx
    lcp, lcx, lcg = arrays(np.zeros(6), np.zeros(6), C, 0.0, (0.0, 0.0, 0.0), False)
    out, gw = np.zeros(6), np.zeros(6)
    read(lcp, lcx, lcg, np.array([0.0, 0.0, 1000.0, 0.0, 0.0, 0.0]), np.zeros(6), QUIET, gw, out)
    assert out[0] == pytest.approx(10.0) and out[2] == pytest.approx(1000.0)


def test_identity_crosstalk_skips_the_product_to_the_bit():
    """A cell without a crosstalk matrix (the identity, LCG_XTALK 0) skips the 6 x 6
    product: the identity's off-diagonal terms add exact zeros for a finite wrench, so
    its readings equal those with the product forced on bit for bit (zero wrenches
    and loads of either sign, tilts, offsets, noise and gravity drawn at random); a
    matrix that is not the identity turns the product on."""
    from rig.layout import LCG_XTALK
    gen = np.random.default_rng(9)
    fast, full, gw = np.zeros(6), np.zeros(6), np.zeros(6)
    for k in range(300):
        w = gen.normal(0.0, 10.0 ** gen.uniform(-3, 4), 6) * (k % 7 != 0)
        pose = gen.normal(0.0, 1e-2, 6)
        lcp, lcx, lcg = arrays(gen.normal(0.0, 5.0, 6), np.full(6, 0.3 * (k % 2)), None,
                               gen.uniform(0.0, 2.0), gen.normal(0.0, 0.05, 3), bool(k % 3))
        auto_zero(lcp, lcx, lcg, gen.normal(0.0, 50.0, 6), gen.normal(0.0, 1e-2, 6))
        assert lcg[LCG_XTALK] == 0.0
        read(lcp, lcx, lcg, w, pose, stream(k, k % 2 == 1), gw, fast)
        lcg[LCG_XTALK] = 1.0
        read(lcp, lcx, lcg, w, pose, stream(k, k % 2 == 1), gw, full)
        assert fast.tobytes() == full.tobytes()
    C = np.eye(6)
    C[4, 1] = 1e-3
    assert arrays(np.zeros(6), np.zeros(6), C)[2][LCG_XTALK] == 1.0


def test_the_record_filter_writes_no_subnormal_numbers():
    """A channel that returns to exactly zero: the 50 Hz filter's decay used to pass
    through subnormal doubles (4.94e-324 in /recorded); they are flushed to zero."""
    import numpy as np
    from rig.acquisition import Acquisition
    acq = Acquisition(1e-3)
    raw = np.zeros((20000, 25))
    raw[:, 0] = np.arange(20000) * 1e-3
    raw[:1000, 5] = 1.0
    out = np.vstack([acq.process(raw[:7000]), acq.process(raw[7000:])])[:, 1:]
    assert not ((out != 0) & (np.abs(out) < np.finfo(float).tiny)).any()
    assert out[50, 4] > 0.99 and out[-1, 4] == 0.0       # 0.5 s: the step still passes (100 Hz record)


@pytest.mark.parametrize("order", [2, 4])
def test_the_compiled_record_filter_is_scipy_sosfilt_to_the_bit(order):
    """rig/acquisition.py runs the low-pass in numba; over blocks of uneven length (the
    record-rate phase carried across them) it must give exactly scipy's sosfilt output
    on the same sections and start state, sampled every tenth tick. Those (the closed
    form of rig/butterworth.py) are scipy.signal.butter's and sosfilt_zi's to round-off
    (tests/test_rig_butterworth.py), and the output then within 1e-14 of the range."""
    from scipy import signal
    from rig.acquisition import Acquisition
    from rig.butterworth import sos_steady_state
    rng = np.random.default_rng(7)
    raw = rng.normal(0.0, 1e3, (9013, 25))
    raw[:, 0] = np.arange(len(raw)) * 1e-3
    acq = Acquisition(1e-3, order=order)
    cuts = (0, 3001, 3001, 7777, len(raw))
    got = np.vstack([acq.process(raw[i:j]) for i, j in zip(cuts[:-1], cuts[1:])])
    zi = sos_steady_state(acq.sos)[:, :, None] * raw[0, 1:][None, None, :]
    want = signal.sosfilt(acq.sos, raw[:, 1:], axis=0, zi=zi)[0][::10]
    assert np.array_equal(got[:, 0], raw[::10, 0]) and np.array_equal(got[:, 1:], want)
    sos = signal.butter(order, 50.0, fs=1000.0, output="sos")
    zi = signal.sosfilt_zi(sos)[:, :, None] * raw[0, 1:][None, None, :]
    scipy_design = signal.sosfilt(sos, raw[:, 1:], axis=0, zi=zi)[0][::10]
    assert np.max(np.abs(got[:, 1:] - scipy_design)) < 1e-14 * np.ptp(raw[:, 1:])


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_velocity_and_acceleration_limits_hold_both_ways(direction):
    """A 50 mm step with vmax = 10 mm/s, amax = 0.2 m/s^2: the drive accelerates at
    exactly amax, cruises at exactly vmax, in either direction."""
    dt = 1e-5
    ax = axis(vmax=0.01, amax=0.2)
    x = step_response(ax, direction * 0.05, 200000, dt)
    v = np.diff(np.concatenate([[0.0], x])) / dt
    assert (direction * v).max() == pytest.approx(0.01, rel=1e-9)
    assert np.abs(v).max() == pytest.approx(0.01, rel=1e-9)
    assert np.abs(np.diff(v)).max() / dt == pytest.approx(0.2, rel=1e-6)
