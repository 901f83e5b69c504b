"""Position servo per axis: a second-order drive with velocity and acceleration limits,
and its encoder (numba kernels over the axis array).

    a = wn^2 (u - x) - 2 zeta wn v,  |a| <= a_max,  |v| <= v_max   (semi-implicit Euler)

u is the servo command, x the actual position (m or rad). The encoder reads x
quantised to its resolution. Axis-array layout `ax[axis, AX_*]`: rig/layout.py; defaults (rig.toml, [servo]) are assumptions for a benchtop simulator:
20 Hz natural frequency, damping 0.7.
"""
from __future__ import annotations

import math

from numba import njit

from rig.layout import AX_AMAX, AX_ENC, AX_U, AX_V, AX_VMAX, AX_WN, AX_X, AX_ZETA, NAX  # noqa: F401


@njit(cache=True, inline="always")
def servo_step(ax, a, dt):
    """Advance axis `a` of the axis array by one tick dt (s)."""
    wn = ax[a, AX_WN]
    acc = wn * wn * (ax[a, AX_U] - ax[a, AX_X]) - 2.0 * ax[a, AX_ZETA] * wn * ax[a, AX_V]
    amax = ax[a, AX_AMAX]
    acc = min(max(acc, -amax), amax)
    v = ax[a, AX_V] + acc * dt
    vmax = ax[a, AX_VMAX]
    v = min(max(v, -vmax), vmax)
    ax[a, AX_V] = v
    ax[a, AX_X] += v * dt


@njit(cache=True, inline="always")
def encoder(ax, a):
    """Encoder reading (m or rad) of axis `a`: position quantised to the resolution."""
    res = ax[a, AX_ENC]
    return math.floor(ax[a, AX_X] / res + 0.5) * res
