"""The load cell's noise generator, drawn inside the compiled tick loop (numba).

Model: white Gaussian noise, independent per channel and per tick, standard deviation
`noise_sd` of the channel (rig.toml [loadcell], N and N.m); the cell scales the
standard normals drawn here (rig/loadcell.py). Stream: SplitMix64 (Steele, Lea &
Flood 2014; the generator Vigna recommends for seeding xoshiro, it passes BigCrush)
for 64-bit draws, and the ziggurat for the normals (Marsaglia & Tsang 2000, Doornik's
2005 form with 128 layers, exact rejection sampling: one draw, one compare and one
multiply a normal 99 % of the time; the tail by Marsaglia's method).
Seeded per chunk of the tick loop (rig/machine.py), reproducible bit for bit.

Why not numpy: the legacy RandomState stream cost a sixth of a fast FC run (a Mersenne
Twister and a polar method, drawn into a (ticks, 6) array before each chunk); drawn
here, in the loop, the six normals of a tick cost a few tens of nanoseconds and no
array (Marsaglia's polar method, tried first, spent 0.03 s of an FC run on its logs). The state is one uint64 word in a 1-array the host owns; an empty array means
a noise-free cell.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, uint64

_GOLDEN = uint64(0x9E3779B97F4A7C15)
_M1 = uint64(0xBF58476D1CE4E5B9)
_M2 = uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = uint64(30), uint64(27), uint64(31), uint64(11)
#: 2^-53: a 53-bit integer to a double in [0, 1)
_TWO_M53 = 1.0 / 9007199254740992.0


@njit(cache=True, inline="always")
def _mix(z):
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit(cache=True, inline="always")
def uniform(rng):
    """A double in [0, 1) from the SplitMix64 state rng[0] (advanced)."""
    s = rng[0] + _GOLDEN
    rng[0] = s
    return float(_mix(s) >> _S11) * _TWO_M53


def _ziggurat_tables(c: int = 128, r: float = 3.442619855899,
                     v: float = 9.91256303526217e-3) -> tuple[np.ndarray, np.ndarray]:
    """Layer edges X (c + 1) and ratios X[i+1] / X[i] (c) of the normal's ziggurat:
    c layers of area v under exp(-x^2 / 2), the base layer with the tail past r
    (Marsaglia & Tsang 2000, in Doornik's 2005 double-precision form)."""
    x = np.zeros(c + 1)
    f = math.exp(-0.5 * r * r)
    x[0] = v / f
    x[1] = r
    for i in range(2, c):
        x[i] = math.sqrt(-2.0 * math.log(v / x[i - 1] + f))
        f = math.exp(-0.5 * x[i] * x[i])
    return x, x[1:] / x[:-1]


_ZX, _ZR = _ziggurat_tables()
_ZTAIL = 3.442619855899
_LAYER = uint64(127)


@njit(cache=True, inline="always")
def _tail(rng, negative):
    """A normal beyond the ziggurat's base (|z| > r), Marsaglia's tail method."""
    while True:
        x = math.log(1.0 - uniform(rng)) / _ZTAIL
        y = math.log(1.0 - uniform(rng))
        if -2.0 * y >= x * x:
            return x - _ZTAIL if negative else _ZTAIL - x


@njit(cache=True, inline="always")
def normal(rng):
    """A standard normal: the ziggurat, one 64-bit draw a sample 99 % of the time (its
    top 53 bits the abscissa, its low 7 the layer)."""
    while True:
        s = rng[0] + _GOLDEN
        rng[0] = s
        z = _mix(s)
        i = int(z & _LAYER)
        u = 2.0 * (float(z >> _S11) * _TWO_M53) - 1.0
        if abs(u) < _ZR[i]:
            return u * _ZX[i]
        if i == 0:
            return _tail(rng, u < 0.0)
        x = u * _ZX[i]
        f0 = math.exp(-0.5 * (_ZX[i] * _ZX[i] - x * x))
        f1 = math.exp(-0.5 * (_ZX[i + 1] * _ZX[i + 1] - x * x))
        if f1 + uniform(rng) * (f0 - f1) < 1.0:
            return x


@njit(cache=True)
def _seed(rng, seed):
    rng[0] = _mix(uint64(seed) + _GOLDEN)


def stream(seed: int, noisy: bool, rng: np.ndarray | None = None) -> np.ndarray:
    """The generator state for `seed` (an integer in [0, 2^63)): a (1,) uint64 array,
    or an empty one when the cell is noise-free. `rng`, an array the caller keeps, is
    re-seeded in place and returned (no array a chunk)."""
    if not noisy:
        return np.zeros(0, dtype=np.uint64)
    if rng is None:
        rng = np.zeros(1, dtype=np.uint64)
    _seed(rng, int(seed))
    return rng


@njit(cache=True)
def normals(rng, n, out):
    """Fill out[:n] with standard normals from the state rng (advanced): the draws a
    sequence of ticks makes, six a tick (tests and diagnostics)."""
    for k in range(n):
        out[k] = normal(rng)
