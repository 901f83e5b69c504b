"""Six-axis load cell: crosstalk, offset, noise, auto-zero and gravity compensation.

Reading (rig axes, N and N.m, compressive VL positive):

    raw  = C (W_specimen + W_gravity(pose)) + offset + noise
    read = raw - zero - comp * (W_gravity(pose) - W_gravity(pose_at_zero))

W_gravity is the weight of the fixture mass hanging below the cell (mass m, centre
of mass r_c in the cell frame), seen in the cell frame as it tilts (small angles):
F = (m g ry, -m g rx, -m g), M = r_c x F. Auto-zero stores the mean raw reading and
the pose at that moment. C is the identity unless a crosstalk matrix is given; with
the identity the reading skips the product (its row sums are the diagonal terms to
the bit: the other terms add exact zeros for a finite wrench).
Noise: white, Gaussian, `LC_NOISE` standard deviation per channel, drawn per reading
from a seeded generator (rig/noise.py). Arrays: `lcp[channel, LC_*]`, `lcx` (6x6
crosstalk), `lcg` = (m, rcx, rcy, rcz, comp on, g-reading at zero x6, crosstalk on); indices in
rig/layout.py.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from rig.noise import normal, stream
from rig.layout import (LC_NOISE, LC_OFFSET, LC_ZERO, LCG_AT_ZERO, LCG_COMP, LCG_MASS,
                        LCG_RCX, LCG_RCY, LCG_RCZ, LCG_XTALK, NLC, NLCG)
GRAVITY_M_S2 = 9.80665


@njit(cache=True, inline="always")
def gravity_wrench(lcg, pose, out):
    """Weight of the fixture in the cell frame at `pose` (small rotations)."""
    mg = lcg[LCG_MASS] * GRAVITY_M_S2
    fx = mg * pose[4]
    fy = -mg * pose[3]
    fz = -mg
    rx, ry, rz = lcg[LCG_RCX], lcg[LCG_RCY], lcg[LCG_RCZ]
    out[0] = fx
    out[1] = fy
    out[2] = fz
    out[3] = ry * fz - rz * fy
    out[4] = rz * fx - rx * fz
    out[5] = rx * fy - ry * fx


@njit(cache=True, inline="always")
def read_sample(lcp, lcx, lcg, w_spec, pose, rng, gw, out):
    """Load-cell reading into `out` (6), its noise drawn from the generator state `rng`
    (rig/noise.py: six standard normals a reading, channel order; an empty `rng` means
    noise-free); `gw` is scratch for the gravity wrench."""
    gravity_wrench(lcg, pose, gw)
    noisy = rng.shape[0] > 0
    xtalk = lcg[LCG_XTALK] != 0.0
    for i in range(6):
        if xtalk:
            acc = 0.0
            for j in range(6):
                acc += lcx[i, j] * (w_spec[j] + gw[j])
        else:
            # the identity's row sum: its off-diagonal terms add exact zeros
            acc = w_spec[i] + gw[i]
        acc += lcp[i, LC_OFFSET] - lcp[i, LC_ZERO]
        if noisy:
            acc += lcp[i, LC_NOISE] * normal(rng)
        if lcg[LCG_COMP] != 0.0:
            acc -= gw[i] - lcg[LCG_AT_ZERO + i]
        out[i] = acc


@njit(cache=True)
def read(lcp, lcx, lcg, w_spec, pose, rng, gw, out):
    """`read_sample` as a call of its own (host side, tests)."""
    read_sample(lcp, lcx, lcg, w_spec, pose, rng, gw, out)


def arrays(offset, noise, crosstalk=None, mass_kg=0.0, com_m=(0.0, 0.0, 0.0),
           compensate=True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lcp, lcx, lcg) arrays of a load cell, SI."""
    lcp = np.zeros((6, NLC))
    lcp[:, LC_OFFSET] = offset
    lcp[:, LC_NOISE] = noise
    lcx = np.eye(6) if crosstalk is None else np.array(crosstalk, dtype=float)
    lcg = np.zeros(NLCG)
    lcg[LCG_XTALK] = 0.0 if np.array_equal(lcx, np.eye(6)) else 1.0
    lcg[LCG_MASS] = mass_kg
    lcg[LCG_RCX:LCG_RCZ + 1] = com_m
    lcg[LCG_COMP] = 1.0 if compensate else 0.0
    return lcp, lcx, lcg


def auto_zero(lcp, lcx, lcg, w_spec, pose) -> None:
    """Zero the cell at the current (noise-free mean) reading and remember the pose."""
    lcp[:, LC_ZERO] = 0.0
    gw = np.zeros(6)
    out = np.zeros(6)
    comp = lcg[LCG_COMP]
    lcg[LCG_COMP] = 0.0
    read(lcp, lcx, lcg, np.asarray(w_spec, float), np.asarray(pose, float), stream(0, False),
         gw, out)
    lcg[LCG_COMP] = comp
    lcp[:, LC_ZERO] = out
    gravity_wrench(lcg, np.asarray(pose, float), gw)
    lcg[LCG_AT_ZERO:LCG_AT_ZERO + 6] = gw
