"""Curve metrics: R^2, RMSE and CORA-style ratings (corridor, phase, size, shape).

The study compares force-displacement curves with CORAplus 4.0.5's shape and phase
scores, and single-element fits with R^2 and RMSE (source study section 8). CORA
(CORrelation and Analysis, PDB) rates a curve y against a reference x on a common
abscissa t over an interval T (sampled uniformly; shifts in samples), each rating in [0, 1]:

- corridor: inner corridor half-width a0 * max|x|, outer b0 * max|x|; a point inside
  the inner one scores 1, outside the outer one 0, between them
  ((outer - |y - x|) / (outer - inner))^kz; the rating is the mean over the points.
- phase: the shift d of y (|d| <= Dmax * T) that maximises the normalised
  cross-correlation; 1 for |d| <= Dmin * T, 0 for |d| >= Dmax * T, between them
  ((Dmax T - |d|) / (Dmax T - Dmin T))^kp.
- size: with y shifted by d, the ratio of the smaller to the larger of the integrals
  of y^2 and x^2, to the power kg.
- shape (progression): with y shifted by d, the cross-correlation coefficient rho of
  the overlapping parts, rated ((1 + rho) / 2)^kv, so rho = 1 scores 1, rho = 0 scores
  0.5 ** kv and anti-correlation 0.

The CORA score is w_corridor * corridor + w_cc * (w_phase * phase + w_size * size +
w_shape * shape). Defaults (CoraParameters) are CORA's published ones as we read
them from the CORA release notes: a0 = 0.05, b0 = 0.5, kz = 2; Dmin = 0.01,
Dmax = 0.12, kp = 1; kg = 1; kv = 1; weights corridor 0.5, cross-correlation 0.5 split
phase 0.25, size 0.25, shape 0.5. This is a re-implementation of the method, not
CORAplus' code; the `CoraParameters` change any of them.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class CoraParameters:
    a0: float = 0.05            # inner corridor half-width, fraction of max |reference|
    b0: float = 0.5             # outer corridor half-width, same
    kz: float = 2.0             # corridor progression exponent
    d_min: float = 0.01         # phase shift scoring 1, fraction of the interval
    d_max: float = 0.12         # phase shift scoring 0 (and the search limit)
    kp: float = 1.0
    kg: float = 1.0
    kv: float = 1.0
    w_corridor: float = 0.5
    w_cross: float = 0.5
    w_phase: float = 0.25
    w_size: float = 0.25
    w_shape: float = 0.5


@dataclass(frozen=True)
class CurveScore:
    r2: float
    rmse: float
    corridor: float
    phase: float
    size: float
    shape: float
    cora: float
    shift_fraction: float       # the phase shift found, fraction of the interval

    def to_dict(self) -> dict:
        return asdict(self)


def r_squared(y, ref) -> float:
    """Coefficient of determination of y against the reference: 1 - SS_res / SS_tot."""
    y, ref = np.asarray(y, float), np.asarray(ref, float)
    ss_tot = np.sum((ref - ref.mean()) ** 2)
    return float(1.0 - np.sum((y - ref) ** 2) / ss_tot) if ss_tot > 0 else float("nan")


def rmse(y, ref) -> float:
    y, ref = np.asarray(y, float), np.asarray(ref, float)
    return float(np.sqrt(np.mean((y - ref) ** 2)))


def corridor_rating(y, ref, p: CoraParameters = CoraParameters()) -> float:
    y, ref = np.asarray(y, float), np.asarray(ref, float)
    scale = np.max(np.abs(ref))
    inner, outer = p.a0 * scale, p.b0 * scale
    d = np.abs(y - ref)
    c = np.clip((outer - d) / (outer - inner), 0.0, 1.0) ** p.kz
    return float(np.mean(np.where(d <= inner, 1.0, c)))


def _overlap(y: np.ndarray, ref: np.ndarray, shift: int):
    """y shifted by `shift` samples (y(t + shift)) and ref on their common part."""
    if shift >= 0:
        return y[shift:], ref[:len(ref) - shift]
    return y[:shift], ref[-shift:]


def _correlation(a: np.ndarray, b: np.ndarray) -> float:
    den = np.sqrt(np.sum(a * a) * np.sum(b * b))
    return float(np.sum(a * b) / den) if den > 0 else 0.0


def best_shift(y, ref, p: CoraParameters = CoraParameters()) -> int:
    """The shift (samples) within +/- d_max * n that maximises the normalised
    cross-correlation of y with the reference."""
    y, ref = np.asarray(y, float), np.asarray(ref, float)
    m = int(np.floor(p.d_max * (len(ref) - 1) + 1e-9))
    shifts = range(-m, m + 1)
    return max(shifts, key=lambda s: (_correlation(*_overlap(y, ref, s)), -abs(s)))


def score(y, ref, p: CoraParameters = CoraParameters()) -> CurveScore:
    """All metrics of y against the reference (same uniform abscissa)."""
    y, ref = np.asarray(y, float), np.asarray(ref, float)
    if y.shape != ref.shape or y.ndim != 1 or len(y) < 10:
        raise ValueError(f"curves must be 1-D of the same length >= 10, got {y.shape}, {ref.shape}")
    n = len(ref) - 1                  # the interval T in samples
    s = best_shift(y, ref, p)
    lo, hi = p.d_min * n, p.d_max * n
    phase = 1.0 if abs(s) <= lo else max(0.0, (hi - abs(s)) / (hi - lo)) ** p.kp
    ys, rs = _overlap(y, ref, s)
    e_y, e_r = np.sum(ys ** 2), np.sum(rs ** 2)
    size = (min(e_y, e_r) / max(e_y, e_r)) ** p.kg if max(e_y, e_r) > 0 else 1.0
    rho = _correlation(ys - ys.mean(), rs - rs.mean()) if np.ptp(ys) > 0 and np.ptp(rs) > 0 \
        else float(np.allclose(ys, rs))
    shape = ((1.0 + rho) / 2.0) ** p.kv
    corridor = corridor_rating(y, ref, p)
    cora = p.w_corridor * corridor + p.w_cross * (p.w_phase * phase + p.w_size * size
                                                  + p.w_shape * shape)
    return CurveScore(r_squared(y, ref), rmse(y, ref), corridor, float(phase), float(size),
                      float(shape), float(cora), s / n)
