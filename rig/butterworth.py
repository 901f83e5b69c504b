"""Digital Butterworth low-pass as second-order sections, in closed form (no scipy.signal).

The record filter (rig/acquisition.py) needs `scipy.signal.butter(N, fc, fs=fs,
output="sos")` and `sosfilt_zi` once per run; importing scipy.signal costs about 2.7 s
of a CLI start (it pulls in scipy.stats), far more than the whole FC run. The design
has a short closed form: with the bilinear transform prewarped at the cut-off,
K = tan(pi fc / fs), the analog prototype's pole pair at angle phi from the negative
real axis, s = -exp(+/- i phi), maps to the digital section

    a = [1, 2 (K^2 - 1) / D, (1 - 2 K cos(phi) + K^2) / D],   D = 1 + 2 K cos(phi) + K^2

with its zeros at z = -1 (numerator [1, 2, 1], DC gain 4 K^2 / D); an odd order's real
pole (phi = 0) gives the first-order section a = [1, -(1 - K) / (1 + K), 0],
numerator [1, 1, 0]. The angles are phi = m pi / (2N), m = N - 1, N - 3, ... >= 0.

Sections come in scipy's order (zpk2sos, pairing "nearest"): the pole farthest from
the unit circle first (the smallest phi), the whole gain (unit gain at DC) in the
first section's numerator. For an odd order scipy pads one zero and one pole at the
origin, and pairs the zero at 0 with the first pole pair nearer to 0 than to -1
(taken from the unit circle inwards): that section's numerator is [1, 1, 0] and the
real pole's [1, 2, 1]. tests/test_rig_butterworth.py checks the coefficients against
scipy.signal.butter to 1e-12 over orders 1-8 and the cut-offs the rig allows.
"""
from __future__ import annotations

import math

import numpy as np


def butter_lowpass_sos(order: int, cutoff_hz: float, fs_hz: float) -> np.ndarray:
    """Sections (order + 1) // 2 x 6 (b0 b1 b2 a0 a1 a2) of the order-N Butterworth
    low-pass with its -3 dB point at `cutoff_hz` for sampling rate `fs_hz` (Hz;
    0 < cutoff < fs / 2, checked by the caller): scipy.signal.butter's sos layout."""
    n = int(order)
    k_ = math.tan(math.pi * (2.0 * cutoff_hz / fs_hz) / 2.0)   # scipy's prewarp, same ops
    kk = k_ * k_
    pairs = []                  # (cos phi, a1, a2), from the unit circle inwards
    for m in range(n - 1, 0, -2):
        c = math.cos(math.pi * m / (2 * n))
        d = 1.0 + 2.0 * k_ * c + kk
        pairs.append((c, 2.0 * (kk - 1.0) / d, (1.0 - 2.0 * k_ * c + kk) / d))
    sections = []
    gain = 1.0
    origin_zero = n % 2 == 1    # scipy's padded zero at 0 (odd order) not yet paired
    for c, a1, a2 in pairs:
        # |p| < |p + 1| for p = (-a1 +/- i sqrt(4 a2 - a1^2)) / 2  <=>  Re p > -1/2
        near_origin = origin_zero and -0.5 * a1 > -0.5
        b = [1.0, 1.0, 0.0] if near_origin else [1.0, 2.0, 1.0]
        origin_zero = origin_zero and not near_origin
        gain *= (1.0 + a1 + a2) / (b[0] + b[1] + b[2])
        sections.append(b + [1.0, a1, a2])
    if n % 2 == 1:
        pr = (1.0 - k_) / (1.0 + k_)
        b = [1.0, 1.0, 0.0] if origin_zero else [1.0, 2.0, 1.0]
        gain *= (1.0 - pr) / (b[0] + b[1] + b[2])
        sections.append(b + [1.0, -pr, 0.0])
    sos = np.array(sections[::-1], dtype=float)      # the farthest from the circle first
    sos[0, :3] *= gain
    return sos


def sos_steady_state(sos: np.ndarray) -> np.ndarray:
    """Initial state (sections x 2) of the sections `sos` for a unit step's steady
    state, as scipy.signal.sosfilt_zi: the direct form II transposed state of each
    section in closed form (zi = A zi + B solved for a biquad), scaled by the DC
    gain of the sections before it."""
    zi = np.empty((sos.shape[0], 2))
    scale = 1.0
    for s in range(sos.shape[0]):
        b0, b1, b2, a0, a1, a2 = (sos[s, j] / sos[s, 3] for j in range(6))
        B0 = b1 - a1 * b0
        B1 = b2 - a2 * b0
        z0 = (B0 + B1) / (1.0 + a1 + a2)
        zi[s, 0] = scale * z0
        zi[s, 1] = scale * (B1 - a2 * z0)
        scale *= (sos[s, 0] + sos[s, 1] + sos[s, 2]) / (sos[s, 3] + sos[s, 4] + sos[s, 5])
    return zi
